"""Referring-point generators: via (Gaussian, clipped), OOD offsets and infeasible points."""
import numpy as np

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
