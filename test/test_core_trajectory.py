"""Trajectory layout: N, anchors, segments, resampling."""
import numpy as np
import pytest

from rev_core import trajectory as T
from rev_core.synthetic import make_demo


@pytest.mark.parametrize('n1,n2', [(16, 9), (20, 9), (10, 8), (3, 2)])
def test_layout_round_trip(n1, n2):
    n = T.total_length(n1, n2)
    assert n == (n1 - 1) * (n2 - 1) + 1
    fine = np.random.default_rng(n1).normal(size=(n, 8))
    anchors = T.anchors_of(fine, n1, n2)
    segs = T.segments_of(fine, n1, n2)
    assert anchors.shape == (n1, 8) and segs.shape == (n1 - 1, n2, 8)
    assert T.anchor_indices(n1, n2)[-1] == n - 1
    for i in range(n1 - 1):
        np.testing.assert_array_equal(segs[i, 0], anchors[i])
        np.testing.assert_array_equal(segs[i, -1], anchors[i + 1])
    np.testing.assert_array_equal(T.join_segments(segs), fine)


def test_wrong_length_and_index_raise():
    with pytest.raises(ValueError):
        T.anchors_of(np.zeros((120, 8)), 16, 9)
    with pytest.raises(IndexError):
        T.segment_of(np.zeros((121, 8)), 15, 16, 9)


def test_resample_keeps_ends_shape_and_unit_quaternions():
    demo = make_demo(np.random.default_rng(0), steps=137)
    fine = T.resample(demo.times, demo.tcp, demo.gripper, 121)
    assert fine.shape == (121, 8)
    np.testing.assert_allclose(fine[0, :3], demo.tcp[0, :3], atol=1e-12)
    np.testing.assert_allclose(fine[-1, :3], demo.tcp[-1, :3], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(fine[:, 3:7], axis=1), 1.0, atol=1e-9)
    assert set(np.unique(fine[:, 7])) <= {0.0, 1.0}
    # quaternions continuous (same hemisphere step to step) despite qw ~ 0
    assert np.all(np.sum(fine[1:, 3:7] * fine[:-1, 3:7], axis=1) > 0.99)
    # positions interpolate the recorded ones (linear in time)
    t = T.resampled_times(demo.times, 121)
    np.testing.assert_allclose(fine[:, 0], np.interp(t, demo.times, demo.tcp[:, 0]), atol=1e-12)


def test_resample_rejects_bad_times():
    with pytest.raises(ValueError):
        T.resample(np.array([0.0, 0.0, 1.0]), np.zeros((3, 7)), np.zeros(3), 10)
