"""Evaluation harness behind `rev eval`: RePR, SuR and SmS per task, setting and method.

Settings (paper section 4 and appendix):
    plain         the task with no referring point (SuR = task success)
    via           a via-point sampled around the task's centroid (the `-via` task)
    ood_0.1..0.4  OOD-yet-feasible: midpoint tcp-object, offset horizontally 0.1 .. 0.4 m
    under_table   infeasible: below the table top
    out_of_reach  infeasible: 2 m above the base

Methods: 'rev' (the local diffusion head) and the LDH replaced by 'linear', 'cubic' or
'min_snap' interpolation; TPP ablation variants 'rev_tpp1', 'rev_tpp2', 'rev_tpp4' re-predict
the temporal slot every 1, 2 or 4 anchor steps (plain 'rev' predicts it once per point).
"""
from dataclasses import asdict, dataclass

import numpy as np

SETTINGS = ('plain', 'via', 'ood_0.1', 'ood_0.2', 'ood_0.3', 'ood_0.4', 'under_table', 'out_of_reach')
METHODS = {
    'rev': dict(interpolator='ldh', tpp_every=None),
    'linear': dict(interpolator='linear', tpp_every=None),
    'cubic': dict(interpolator='cubic', tpp_every=None),
    'min_snap': dict(interpolator='min_snap', tpp_every=None),
    'rev_tpp1': dict(interpolator='ldh', tpp_every=1),
    'rev_tpp2': dict(interpolator='ldh', tpp_every=2),
    'rev_tpp4': dict(interpolator='ldh', tpp_every=4),
}
EPSILON_M = 0.05


@dataclass
class EpisodeOutcome:
    """One evaluated roll-out.

    Args:
        task: task name.
        setting: one of SETTINGS.
        method: one of METHODS.
        seed: scene seed.
        task_success: the task's own success check at the end.
        min_distance_m: closest tcp approach to the referring point (None for 'plain').
        tcp_path: (T, 3) executed tcp positions at the control rate.
        dt: control period, s.
    """

    task: str
    setting: str
    method: str
    seed: int
    task_success: bool
    min_distance_m: float | None
    tcp_path: np.ndarray
    dt: float


def referring_point_for(setting: str, task, tcp, object_position, seed: int):
    """The referring point (3,) of `setting` for a scene, or None for 'plain'."""
    from sim_bridge import referring_points as rp
    if setting == 'plain':
        return None
    if setting == 'via':
        return np.asarray(rp.via_point(task, rp.via_rng(seed), tcp, object_position))
    if setting.startswith('ood_'):
        offset = float(setting.split('_')[1])
        return np.asarray(rp.ood_points(tcp, object_position, offsets=(offset,))[0])
    infeasible = rp.infeasible_points(object_position)
    key = 'under_table' if setting == 'under_table' else 'out_of_reach'
    return np.asarray(infeasible[key])


def default_grid():
    """(method, setting) pairs of the full evaluation: ReV on every setting, the interpolation
    baselines and the TPP-frequency ablation on the `via` setting."""
    grid = [('rev', s) for s in SETTINGS]
    grid += [(m, 'via') for m in METHODS if m != 'rev']
    return grid


def run_in_process(task_name: str, checkpoint, seeds, grid, progress: bool = True):
    """Evaluate (method, setting) pairs of `grid` on `seeds` in the fast in-process path.

    Returns:
        A list of EpisodeOutcome, one per (method, setting, seed).
    """
    from tqdm import tqdm

    from rev_core.policy import RevPolicy
    from rev_ros.rollout.inprocess import run_episode
    from rev_ros.arm.kinematics import PiperKinematics
    from rev_ros.rollout.policy_controller import PolicyController
    from rev_ros.arm.servo import ArmServo, ServoConfig
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    task = load_task(task_name)
    world = SimWorld(task)
    kin = PiperKinematics()
    outcomes = []
    jobs = [(m, s, seed) for m, s in grid for seed in seeds]
    bar = tqdm(jobs, desc=f'eval {task_name}', unit='ep', disable=not progress)
    policies = {}
    try:
        for method, setting, seed in bar:
            if method not in policies:
                policies[method] = RevPolicy.from_checkpoint(checkpoint, **METHODS[method])
            world.reset(seed)
            point = referring_point_for(setting, task, world.tcp_pose()[:3], world.object_position(), seed)
            controller = PolicyController(policies[method])
            controller.referring_point = point
            servo = ArmServo(ServoConfig(rate_hz=world.sim.physics_hz), kin)
            result = run_episode(world, controller, servo, seed, referring_point=point)
            outcomes.append(EpisodeOutcome(task_name, setting, method, seed, bool(result.task_success),
                                           result.min_distance_to_point, np.asarray(result.tcp_positions),
                                           float(task.dt)))
            bar.set_postfix(method=method, setting=setting)
    finally:
        world.close()
    return outcomes


def summarise(outcomes, sms_lambda: float):
    """Rows {task, setting, method, episodes, RePR, SuR, SmS, jerk} over grouped outcomes."""
    from rev_core import metrics
    groups = {}
    for o in outcomes:
        groups.setdefault((o.task, o.setting, o.method), []).append(o)
    rows = []
    for (task, setting, method), group in groups.items():
        has_point = group[0].min_distance_m is not None
        dist = np.array([o.min_distance_m if has_point else 0.0 for o in group])
        succ = np.array([o.task_success for o in group], dtype=bool)
        paths = [o.tcp_path for o in group]
        reached = dist <= EPSILON_M
        ok = reached & succ
        rows.append({
            'task': task, 'setting': setting, 'method': method, 'episodes': len(group),
            'RePR': float(np.mean(reached)) if has_point else None,
            'SuR': float(np.mean(ok)),
            'SmS': (float(np.mean([metrics.smoothness(p, sms_lambda) for p, k in zip(paths, ok) if k]))
                    if ok.any() else None),
            'jerk': float(np.mean([metrics.rms_jerk(p, group[0].dt) for p in paths])),
            'mean_min_distance_m': float(np.mean(dist)) if has_point else None,
        })
    return rows


def _pct(x):
    return '-' if x is None else f'{100 * x:.0f}%'


def markdown_table(rows) -> str:
    """The rows as a Markdown table."""
    lines = ['| task | setting | method | episodes | RePR | SuR | SmS | RMS jerk (m/s^3) | mean min dist (cm) |',
             '|---|---|---|---:|---:|---:|---:|---:|---:|']
    for r in rows:
        sms = '-' if r['SmS'] is None or not np.isfinite(r['SmS']) else f'{r["SmS"]:.4f}'
        dist = '-' if r['mean_min_distance_m'] is None else f'{100 * r["mean_min_distance_m"]:.1f}'
        lines.append(f'| {r["task"]} | {r["setting"]} | {r["method"]} | {r["episodes"]} | {_pct(r["RePR"])} | '
                     f'{_pct(r["SuR"])} | {sms} | {r["jerk"]:.2f} | {dist} |')
    return '\n'.join(lines)


def outcome_records(outcomes):
    """JSON-friendly dicts of the outcomes (paths dropped)."""
    return [{k: v for k, v in asdict(o).items() if k != 'tcp_path'} for o in outcomes]
