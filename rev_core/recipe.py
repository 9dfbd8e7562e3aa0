"""Data recipe (paper section 3.4): synthetic referring actions blended into a demonstration.

A training sample draws the history/future split i from a Gaussian, a referring slot
k in i+1 .. N1-2 (uniform; the last anchor, the task's goal, is never moved), perturbs the
translation of ANCHOR k (fine index c = k (N2 - 1)) by Gaussian noise clipped to the
workspace box, and blends the displacement into the fine trajectory around c with the
7th-order smoothstep

    s(u) = 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7,   s(0) = 0, s(1) = 1,
    s', s'', s''' = 0 at u = 0 and u = 1,

rising over [c - w_l, c] and falling over [c, c + w_r]. Position, velocity, acceleration
and jerk are therefore continuous with the original at both window ends (and at c), and
the blended trajectory hits the perturbed point exactly at c, so the TPP label k is exact.
"""
from __future__ import annotations

import numpy as np

from rev_core.actions import TRANS
from rev_core.config import RecipeConfig


def smoothstep7(u: np.ndarray) -> np.ndarray:
    """7th-order smoothstep on u in [0, 1] (clipped outside)."""
    u = np.clip(u, 0.0, 1.0)
    return u ** 4 * (35 - 84 * u + 70 * u ** 2 - 20 * u ** 3)


def blend_profile(n: int, c: int, left: int, right: int) -> np.ndarray:
    """(n,) weights: 0 outside [c-left, c+right], 1 at c, smoothstep7 in between."""
    idx = np.arange(n, dtype=np.float64)
    w = np.zeros(n)
    if left > 0:
        w = np.where(idx <= c, smoothstep7((idx - (c - left)) / left), w)
    if right > 0:
        w = np.where(idx >= c, smoothstep7(((c + right) - idx) / right), w)
    w[c] = 1.0
    return w


def blend_point(fine: np.ndarray, c: int, point: np.ndarray, half_window: int) -> np.ndarray:
    """Move fine[c]'s translation to `point`, blending the displacement with smoothstep7.

    The window is clipped to the trajectory so the first and last actions never move.

    Args:
        fine: (N, 8) actions.
        c: fine index of the referring action, 0 < c < N - 1.
        point: (3,) new translation, m.
        half_window: fine steps on each side.

    Returns:
        (N, 8) blended copy with out[c, :3] == point exactly.
    """
    n = len(fine)
    if not 0 < c < n - 1:
        raise IndexError(f'blend index {c} must be inside 1..{n - 2}')
    left, right = min(half_window, c), min(half_window, n - 1 - c)
    out = fine.copy()
    delta = np.asarray(point, dtype=np.float64) - fine[c, TRANS]
    out[:, TRANS] += blend_profile(n, c, left, right)[:, None] * delta
    out[c, TRANS] = point
    return out


def sample_split(rng: np.random.Generator, n1: int, cfg: RecipeConfig) -> int:
    """History/future split i ~ N(mean * N1, std * N1), rounded, clipped to 0 .. N1-3."""
    i = rng.normal(cfg.split_mean * n1, cfg.split_std * n1)
    return int(np.clip(np.rint(i), 0, n1 - 3))


def perturb_point(rng: np.random.Generator, p: np.ndarray, cfg: RecipeConfig) -> np.ndarray:
    """(3,) p + N(0, sigma^2 I) clipped to the workspace box, m."""
    q = np.asarray(p) + rng.normal(0.0, cfg.sigma_m, 3)
    return np.clip(q, cfg.workspace_min, cfg.workspace_max)


def apply_recipe(rng: np.random.Generator, fine: np.ndarray, n1: int, n2: int,
                 cfg: RecipeConfig) -> tuple[np.ndarray, int, int | None, np.ndarray | None]:
    """One augmented training trajectory.

    Args:
        rng: random generator.
        fine: (N, 8) resampled demonstration.
        n1: anchors.
        n2: actions per segment.
        cfg: recipe configuration.

    Returns:
        (fine', i, k, point): the (possibly blended) (N, 8) trajectory, the split i, the
        referring slot k (> i; None when this sample has no referring action) and its
        (3,) point (None likewise).
    """
    i = sample_split(rng, n1, cfg)
    if rng.random() >= cfg.perturb_prob:
        return fine, i, None, None
    k = int(rng.integers(i + 1, n1 - 1))  # i+1 .. N1-2
    c = k * (n2 - 1)
    point = perturb_point(rng, fine[c, TRANS], cfg)
    return blend_point(fine, c, point, cfg.blend_half_window), i, k, point
