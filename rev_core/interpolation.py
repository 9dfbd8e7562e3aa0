"""Interpolation baselines that replace the LDH (ablation of the coupled heads).

Each maps the anchors and a segment index i to N2 actions that pass EXACTLY through
anchors i and i+1 (first and last sample are copies of them):

* 'linear'   translation linear in time;
* 'cubic'    natural cubic spline through all N1 anchors (knots at 0, 1, .., N1-1);
* 'min_snap' per segment the degree-7 polynomial with the anchor positions, velocities from
             central differences of the neighbouring anchors, and zero acceleration and jerk
             at both ends; with these 8 boundary conditions it is the unique minimiser of
             the integrated squared snap.

Rotation is slerped between the two anchors in all three; the gripper is held at anchor
i's value and switches to anchor i+1's on the last sample.
"""
from __future__ import annotations

from math import factorial
from typing import Callable

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from rev_core.actions import GRIPPER, ROT, TRANS, make_continuous

Interpolator = Callable[[np.ndarray, int, int], np.ndarray]


def _rotation_and_gripper(anchors: np.ndarray, i: int, u: np.ndarray, out: np.ndarray) -> np.ndarray:
    q = make_continuous(anchors[i:i + 2, ROT])
    out[:, ROT] = Slerp([0.0, 1.0], Rotation.from_quat(q))(u).as_quat()
    if np.dot(out[0, ROT], anchors[i, ROT]) < 0:
        out[:, ROT] = -out[:, ROT]
    out[:, GRIPPER] = anchors[i, GRIPPER]
    out[0], out[-1] = anchors[i], anchors[i + 1]  # exact end points
    return out


def linear(anchors: np.ndarray, i: int, n2: int) -> np.ndarray:
    """Linear translation, slerped rotation.

    Args:
        anchors: (N1, 8) physical anchors.
        i: segment index, 0 <= i <= N1 - 2.
        n2: samples per segment.

    Returns:
        (N2, 8) actions.
    """
    u = np.linspace(0.0, 1.0, n2)
    out = np.empty((n2, anchors.shape[1]))
    out[:, TRANS] = (1 - u)[:, None] * anchors[i, TRANS] + u[:, None] * anchors[i + 1, TRANS]
    return _rotation_and_gripper(anchors, i, u, out)


def cubic(anchors: np.ndarray, i: int, n2: int) -> np.ndarray:
    """Natural cubic spline of the translation through all anchors (arguments as `linear`)."""
    u = np.linspace(0.0, 1.0, n2)
    spline = CubicSpline(np.arange(len(anchors)), anchors[:, TRANS], bc_type='natural')
    out = np.empty((n2, anchors.shape[1]))
    out[:, TRANS] = spline(i + u)
    return _rotation_and_gripper(anchors, i, u, out)


def _anchor_velocity(p: np.ndarray, j: int) -> np.ndarray:
    """Velocity (per unit anchor time) at anchor j by central / one-sided differences."""
    if 0 < j < len(p) - 1:
        return (p[j + 1] - p[j - 1]) / 2
    return p[1] - p[0] if j == 0 else p[-1] - p[-2]


def septic_coefficients(p0, p1, v0, v1) -> np.ndarray:
    """Coefficients c (8, D) of x(u) = sum c_n u^n on [0, 1] with x, x', x'', x''' given.

    Args:
        p0, p1: (D,) end positions.
        v0, v1: (D,) end velocities (acceleration and jerk are zero at both ends).

    Returns:
        (8, D) coefficients, lowest power first.
    """
    m = np.zeros((8, 8))
    rhs = np.zeros((8, len(p0)))
    for d in range(4):  # derivative order d: row d at u = 0, row 4 + d at u = 1
        m[d, d] = factorial(d)
        for n in range(d, 8):
            m[4 + d, n] = factorial(n) / factorial(n - d)
    rhs[0], rhs[1], rhs[4], rhs[5] = p0, v0, p1, v1
    return np.linalg.solve(m, rhs)


def min_snap(anchors: np.ndarray, i: int, n2: int) -> np.ndarray:
    """Degree-7 minimum-snap segment (arguments as `linear`)."""
    u = np.linspace(0.0, 1.0, n2)
    p = anchors[:, TRANS]
    c = septic_coefficients(p[i], p[i + 1], _anchor_velocity(p, i), _anchor_velocity(p, i + 1))
    out = np.empty((n2, anchors.shape[1]))
    out[:, TRANS] = np.vander(u, 8, increasing=True) @ c
    return _rotation_and_gripper(anchors, i, u, out)


INTERPOLATORS: dict[str, Interpolator] = {'linear': linear, 'cubic': cubic, 'min_snap': min_snap}
