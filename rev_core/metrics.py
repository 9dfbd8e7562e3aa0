"""Evaluation metrics of the paper (section 4.1) plus a true jerk measure; numpy only.

    d_i   = min_t || p_i(t) - P ||                     (closest approach to the point)
    RePR  = 1/M  sum_i [d_i <= eps]                      eps = 0.05 m
    SuR   = 1/M  sum_i [d_i <= eps and S_i = 1]
    J_i   = 1/(N-1) sum_t || p_{i,t+1} - p_{i,t} ||      (mean step length, m)
    s_i   = exp(-J_i / lambda)                           lambda = 0.01 m by default
    SmS   = 1/M' sum over the M' roll-outs meeting the SuR criterion of s_i (nan if M' = 0)

Note J_i is, as in the paper, a mean step length (it rewards slow motion as much as smooth
motion); `rms_jerk` is the third finite difference of position divided by dt^3, m/s^3.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

PENETRATION_EPS_M = 0.05
SMOOTHNESS_LAMBDA_M = 0.01


def closest_distance(positions: np.ndarray, point: np.ndarray) -> float:
    """d_i: min over t of ||p(t) - point||, m; positions (T, 3), point (3,)."""
    return float(np.min(np.linalg.norm(np.asarray(positions)[:, :3] - np.asarray(point)[None], axis=1)))


def penetrated(positions: np.ndarray, point: np.ndarray, eps: float = PENETRATION_EPS_M) -> bool:
    """d_i <= eps."""
    return closest_distance(positions, point) <= eps


def repr_rate(trajectories: Sequence[np.ndarray], points: Sequence[np.ndarray],
              eps: float = PENETRATION_EPS_M) -> float:
    """RePR: fraction of roll-outs passing within eps of their referring point.

    Args:
        trajectories: M arrays (T_i, >=3) of end-effector positions, m.
        points: M referring points (3,), m.
        eps: penetration tolerance, m.

    Returns:
        RePR in [0, 1].
    """
    return float(np.mean([penetrated(p, q, eps) for p, q in zip(trajectories, points)]))


def sur_mask(trajectories, points, successes, eps: float = PENETRATION_EPS_M) -> np.ndarray:
    """(M,) bool: penetration and task success (the SuR criterion)."""
    return np.array([penetrated(p, q, eps) and bool(s) for p, q, s in zip(trajectories, points, successes)])


def success_rate(trajectories, points, successes, eps: float = PENETRATION_EPS_M) -> float:
    """SuR: fraction of roll-outs that penetrate AND complete the task (S_i = 1)."""
    return float(np.mean(sur_mask(trajectories, points, successes, eps)))


def mean_step_length(positions: np.ndarray) -> float:
    """J_i = mean over t of ||p_{t+1} - p_t||, m; positions (T, >=3)."""
    p = np.asarray(positions)[:, :3]
    return float(np.mean(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def smoothness(positions: np.ndarray, lam: float = SMOOTHNESS_LAMBDA_M) -> float:
    """s_i = exp(-J_i / lambda)."""
    return float(np.exp(-mean_step_length(positions) / lam))


def smoothness_score(trajectories, points, successes, lam: float = SMOOTHNESS_LAMBDA_M,
                     eps: float = PENETRATION_EPS_M) -> float:
    """SmS: mean s_i over the roll-outs meeting the SuR criterion (nan when there are none)."""
    keep = sur_mask(trajectories, points, successes, eps)
    if not keep.any():
        return float('nan')
    return float(np.mean([smoothness(p, lam) for p, k in zip(trajectories, keep) if k]))


def rms_jerk(positions: np.ndarray, dt: float) -> float:
    """RMS of ||third finite difference of position|| / dt^3, m/s^3; positions (T >= 4, >=3)."""
    p = np.asarray(positions)[:, :3]
    if len(p) < 4:
        raise ValueError('need at least 4 positions for a jerk')
    j = np.diff(p, n=3, axis=0) / dt ** 3
    return float(np.sqrt(np.mean(np.sum(j ** 2, axis=1))))
