"""Referring-point generators: via (Gaussian, clipped), OOD offsets and infeasible points."""
import numpy as np
import pytest

from sim_bridge.referring_points import (SHOULDER, infeasible_points, ood_points, via_centroid, via_point,
                                         via_rng)
from sim_bridge.tasks import load_task

TCP = np.array([0.263, 0.0, 0.262])
OBJ = np.array([0.25, -0.1, 0.02])


def test_via_points_are_gaussian_around_the_centroid_and_clipped():
    task = load_task('pick_place-via')
    pts = np.array([via_point(task, via_rng(s), TCP, OBJ) for s in range(400)])
    centre = via_centroid(task, TCP, OBJ)
    assert np.allclose(centre, 0.5 * (TCP + OBJ) + [0, 0, task.via_lift_m])
    assert np.linalg.norm(pts.mean(axis=0) - centre) < 0.01
    assert np.allclose(pts.std(axis=0), task.via_sigma_m, rtol=0.2)
    assert np.all(pts[:, 2] >= task.via_min_height_m - 1e-12)
    assert np.all(np.linalg.norm(pts - SHOULDER, axis=1) <= task.via_max_reach_m + 1e-9)
    assert np.array_equal(via_point(task, via_rng(3), TCP, OBJ), via_point(task, via_rng(3), TCP, OBJ))


def test_via_point_clipping_keeps_far_and_low_samples_inside():
    task = load_task('lift-via')
    low = via_point(task, via_rng(0), [0.3, 0, -0.5], [0.3, 0, -0.5])
    assert low[2] >= task.via_min_height_m
    far = via_point(task, via_rng(0), [2.0, 0, 0.3], [2.0, 0, 0.3])
    assert np.linalg.norm(far - SHOULDER) <= task.via_max_reach_m + 1e-9


def test_ood_points_are_perpendicular_offsets_of_the_midpoint():
    offsets = (0.1, 0.2, 0.3, 0.4)
    pts = ood_points(TCP, OBJ, offsets)
    assert pts.shape == (4, 3)
    mid = 0.5 * (TCP + OBJ)
    approach = (OBJ - TCP)[:2] / np.linalg.norm((OBJ - TCP)[:2])
    for d, p in zip(offsets, pts):
        delta = p[:2] - mid[:2]
        assert np.isclose(np.linalg.norm(delta), d)
        assert abs(delta @ approach) < 1e-9
        assert p[2] >= 0.05
    sides = {tuple(np.round(ood_points(TCP, OBJ, side=s)[0], 6)) for s in (1, -1)}
    assert len(sides) == 2
    assert np.array_equal(ood_points(TCP, OBJ), ood_points(TCP, OBJ))
    picked = ood_points(TCP, OBJ, rng=np.random.default_rng(0))
    assert any(np.allclose(picked, ood_points(TCP, OBJ, side=s)) for s in (1, -1))


def test_infeasible_points():
    pts = infeasible_points(OBJ)
    assert pts['under_table'][2] < 0 and np.isclose(pts['under_table'][2], -0.1)
    assert np.linalg.norm(pts['out_of_reach'] - SHOULDER) > 1.0
    assert set(infeasible_points()) == {'under_table', 'out_of_reach'}


# ------------------------------------------------------------------ the settings registry
def test_registry_lists_the_settings_and_accepts_new_ones():
    from sim_bridge import referring_points as rp
    assert {'plain', 'via', 'ood_0.1', 'ood_0.4', 'detour', 'under_table', 'out_of_reach'} <= set(rp.setting_names())
    facts = rp.SceneFacts(load_task('pick_place'), 3, np.append(TCP, [1, 0, 0, 0]), OBJ)
    assert rp.make_setting('plain', facts).point is None
    assert rp.make_setting('under_table', facts).feasible is False
    via = rp.make_setting('via', facts)
    assert via.points.shape == (1, 3) and via.motion is None
    rp.register_setting('test_two_points', lambda f: rp.ReferringSetting(np.stack([f.object_position, TCP])))
    try:
        assert rp.make_setting('test_two_points', facts).points.shape == (2, 3)
        with pytest.raises(ValueError):
            rp.register_setting('test_two_points', lambda f: rp.ReferringSetting())
    finally:
        del rp.SETTINGS['test_two_points']
    with pytest.raises(KeyError, match='known'):
        rp.make_setting('nope', facts)


def test_path_distance_measures_segments():
    from sim_bridge.referring_points import path_distance
    path = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    assert path_distance(path, [0.5, 0.3, 0.0]) == pytest.approx(0.3)
    assert path_distance(path, [2.0, 0.0, 0.0]) == pytest.approx(1.0)


@pytest.fixture(scope='module')
def scene_settings():
    from rev_ros.evaluation.settings import SceneSettings
    from sim_bridge.world import SimWorld
    task = load_task('pick_place')
    world = SimWorld(task)
    yield task, world, SceneSettings(task, cache_dir=None)
    world.close()


@pytest.mark.slow
def test_ood_points_of_the_held_out_seeds_are_ik_reachable_at_the_stated_distance(scene_settings):
    """200 held-out seeds (10000-10199: those of every README table and 100 more), issue 9's count."""
    from rev_ros.arm.kinematics import PiperKinematics
    from rev_ros.evaluation.settings import task_orientations
    from sim_bridge.referring_points import OOD_OFFSETS_M, ood_point
    task, world, settings = scene_settings
    kin = PiperKinematics()
    for seed in range(10000, 10200):
        world.reset(seed)
        facts = settings.facts(world, seed)
        centre = via_centroid(task, facts.tcp_pose7[:3], facts.object_position)
        quats = task_orientations(world)
        for d in OOD_OFFSETS_M:
            p = ood_point(facts, d)
            assert abs(np.linalg.norm(p - centre) - d) < 1e-3, (seed, d)
            assert p[2] >= 0.05
            for quat in quats:  # reachable: the IK's joints put the tcp within 1 mm (checked by FK)
                res = settings.solver.solve(p, quat, world.state().q6)
                assert kin.within_limits(res.q, tol=1e-6)
                assert np.linalg.norm(kin.fk(res.q).position - p) < 1e-3, (seed, d)
        if seed < 10003:
            assert np.array_equal(ood_point(facts, 0.3), ood_point(settings.facts(world, seed), 0.3))


def test_detour_points_are_missed_by_the_expert_and_cached(tmp_path):
    from rev_ros.evaluation.settings import SceneSettings
    from sim_bridge.referring_points import DETOUR_MIN_MISS_M, path_distance
    from sim_bridge.world import SimWorld
    task = load_task('lift')
    world = SimWorld(task)
    try:
        first = SceneSettings(task, cache_dir=tmp_path)
        points = [first.setting('detour', world, seed).point for seed in (0, 1)]
        assert first.expert.runs == 2
        again = SceneSettings(task, cache_dir=tmp_path)
        for seed, p in zip((0, 1), points):
            assert np.array_equal(again.setting('detour', world, seed).point, p)
            path = again.expert.get(world, seed)
            assert path_distance(path, p) >= DETOUR_MIN_MISS_M and p[2] >= 0.05
        assert again.expert.runs == 0  # from the cache
        world.reset(1)
        assert np.linalg.norm(path[0] - world.tcp_pose()[:3]) < 1e-6  # the executed path starts at the tcp
    finally:
        world.close()
