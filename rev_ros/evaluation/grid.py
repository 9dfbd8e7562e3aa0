"""What `rev eval` evaluates: the settings, the methods and the default (method, setting) grid.

Settings come from the registry of `sim_bridge.referring_points` (plain, via, ood_0.1..0.4,
detour, under_table, out_of_reach, and whatever is registered there); the scene facts they
need (IK reachability, the expert's executed path) from `rev_ros.evaluation.settings`.

Methods (all through the same PolicyController and ArmServo, built by rev_core.methods.load_method):
    rev                   ReV (LDH), TPP once per point
    linear, cubic, min_snap   the LDH replaced by interpolation
    rev_tpp1/2/4          TPP re-run every 1, 2, 4 anchor steps
    none                  the ReV checkpoint with the point withheld (RePR floor; one roll-out per
                          seed scores every setting, see EpisodeRunner.run_group)
    guided                a DP without point conditioning, steered by guidance (dp checkpoint;
                          ReV's GDH with the point withheld when no dp checkpoint is given)
    dp_concat             the DP baseline, point concatenated (needs a dp checkpoint)
"""
from sim_bridge.referring_points import setting_names

SETTINGS = setting_names()
METHODS = {
    'rev': dict(method='rev'),
    'linear': dict(method='linear'),
    'cubic': dict(method='cubic'),
    'min_snap': dict(method='min_snap'),
    'rev_tpp1': dict(method='rev', tpp_every=1),
    'rev_tpp2': dict(method='rev', tpp_every=2),
    'rev_tpp4': dict(method='rev', tpp_every=4),
    'rev_unguarded': dict(method='rev', gripper_guard=(0, 0)),  # the paper's TPP argmax (no gripper guard)
    # moving points aimed where they were seen; planned targets streamed as planned
    'rev_no_lead': dict(method='rev', controller=dict(lead_moving_points=False)),
    'rev_no_follow': dict(method='rev', controller=dict(follow_moving_points=False)),
    'none': dict(method='none'),
    'guided': dict(method='guided'),
    'dp_concat': dict(method='dp_concat'),
}
POINT_BLIND = ('none',)  # never see the points: one roll-out per seed scores every setting (run_group)
DP_METHODS = ('dp_concat',)  # need a dp_concat checkpoint; 'guided' prefers one
BASELINE_SETTINGS = ('via', 'detour')


def default_grid(dp_available: bool = True):
    """(method, setting) pairs of the full evaluation: ReV on every setting; the baselines
    (interpolators, none, guided, dp_concat when a dp checkpoint exists) on via and detour;
    the TPP-frequency ablation on via."""
    grid = [('rev', s) for s in SETTINGS]
    for m in ('linear', 'cubic', 'min_snap', 'none', 'guided') + (DP_METHODS if dp_available else ()):
        grid += [(m, s) for s in BASELINE_SETTINGS]
    grid += [(m, 'via') for m in ('rev_tpp1', 'rev_tpp2', 'rev_tpp4')]
    return grid
