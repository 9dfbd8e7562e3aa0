"""`none` never sees the points, so one roll-out per seed scores every setting (issue 9: the full
grid's time): its grouped outcomes equal the outcomes of running each setting on its own, and
grouping keeps every other job apart."""
import numpy as np
import pytest

from rev_ros.evaluation.episodes import EpisodeRunner, EvalSpec, group_jobs
from rev_ros.paths import checkpoint_path

pytestmark = pytest.mark.slow


def test_grouping_joins_only_the_point_blind_jobs():
    jobs = [('rev', 'via', 1, 0), ('none', 'via', 1, 0), ('none', 'detour', 1, 0), ('none', 'via', 2, 0),
            ('linear', 'detour', 1, 0), ('none', 'detour', 2, 0)]
    groups = group_jobs(jobs)
    assert groups == [([0], ('rev', ('via',), 1, 0)), ([1, 2], ('none', ('via', 'detour'), 1, 0)),
                      ([3, 5], ('none', ('via', 'detour'), 2, 0)), ([4], ('linear', ('detour',), 1, 0))]
    assert sorted(i for indices, _ in groups for i in indices) == list(range(len(jobs)))


def test_one_none_roll_out_scores_every_setting_as_separate_runs_do():
    runner = EpisodeRunner(EvalSpec('pick_place', str(checkpoint_path('pick_place')), cache_dir=None, ddim_steps=3))
    try:
        seed = 10003
        alone = [runner.run(('none', s, seed)) for s in ('via', 'detour')]
        grouped = runner.run_group(('none', ('via', 'detour'), seed))
    finally:
        runner.close()
    for a, g in zip(alone, grouped):
        assert (g.setting, g.method, g.seed) == (a.setting, a.method, a.seed)
        np.testing.assert_array_equal(g.tcp_path, a.tcp_path)
        np.testing.assert_array_equal(g.points, a.points)
        assert g.min_distance_m == a.min_distance_m
        assert (g.task_success, g.failure, g.grasp_offset_m) == (a.task_success, a.failure, a.grasp_offset_m)
    assert alone[0].min_distance_m != alone[1].min_distance_m  # two different points were scored
