"""Interpolation baselines pass exactly through the anchors."""
import numpy as np
import pytest

from rev_core.interpolation import INTERPOLATORS, septic_coefficients
from rev_core.actions import normalize_quat


def _anchors(n1=8, seed=0):
    rng = np.random.default_rng(seed)
    a = np.zeros((n1, 8))
    a[:, :3] = np.cumsum(rng.normal(0, 0.05, (n1, 3)), 0)
    a[:, 3:7] = normalize_quat(np.array([1, 0, 0, 0.1]) + rng.normal(0, 0.1, (n1, 4)))
    a[:, 7] = (np.arange(n1) >= n1 // 2).astype(float)
    return a


@pytest.mark.parametrize('name', sorted(INTERPOLATORS))
def test_exact_through_anchors(name):
    a = _anchors()
    for i in range(len(a) - 1):
        seg = INTERPOLATORS[name](a, i, 9)
        assert seg.shape == (9, 8)
        np.testing.assert_array_equal(seg[0], a[i])
        np.testing.assert_array_equal(seg[-1], a[i + 1])
        np.testing.assert_allclose(np.linalg.norm(seg[:, 3:7], axis=1), 1, atol=1e-9)
        assert np.all(seg[:-1, 7] == a[i, 7])  # gripper step-held


def test_linear_midpoint_and_cubic_continuity():
    a = _anchors()
    lin = INTERPOLATORS['linear'](a, 2, 5)
    np.testing.assert_allclose(lin[2, :3], (a[2, :3] + a[3, :3]) / 2, atol=1e-12)
    n2 = 401  # dense samples: one-sided slopes converge to the spline's derivative
    s1, s2 = INTERPOLATORS['cubic'](a, 2, n2), INTERPOLATORS['cubic'](a, 3, n2)
    v1, v2 = (s1[-1, :3] - s1[-2, :3]) * (n2 - 1), (s2[1, :3] - s2[0, :3]) * (n2 - 1)
    np.testing.assert_allclose(v1, v2, atol=1e-2 * np.abs(v1).max())  # C1 across the anchor
    lin1, lin2 = INTERPOLATORS['linear'](a, 2, n2), INTERPOLATORS['linear'](a, 3, n2)
    assert np.abs((lin1[-1, :3] - lin1[-2, :3]) - (lin2[1, :3] - lin2[0, :3])).max() * (n2 - 1) > 1e-2


def test_septic_boundary_conditions():
    c = septic_coefficients(np.array([0.2]), np.array([1.0]), np.array([0.5]), np.array([-0.3]))
    p = np.polynomial.Polynomial(c[:, 0])
    np.testing.assert_allclose([p(0), p(1), p.deriv()(0), p.deriv()(1)], [0.2, 1.0, 0.5, -0.3], atol=1e-9)
    for d in (2, 3):
        np.testing.assert_allclose([p.deriv(d)(0), p.deriv(d)(1)], [0, 0], atol=1e-8)
