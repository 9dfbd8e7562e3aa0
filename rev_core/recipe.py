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

With `gripper_guard_steps` > 0 (beyond the paper), the blend windows are shortened to keep that
many fine steps clear of every gripper change, and k is drawn only among the slots that keep at
least half a window on each side. Meant to stop teaching the arm to leave the cube while the
fingers close (what failed `detour` episodes did); on pick_place it lowered the success rates
(README), so the bundled recipes keep it off.

With `referring_slots` (beyond the paper) k is drawn only among the listed slots after i (a
sample without one gets no referring action): push pushes the block over fixed anchors (fine
steps 54-96 of the expert, anchors 6.75-12 for N2 = 9), and a referring action drawn there
shifts the push itself in the training trajectory (with the 16-step window, by 75% of the
perturbation for k = 6), teaching pushes that miss the block.

With `passed_point_prob` > 0 (beyond the paper), that share of the samples first gets a
referring action in the history (slot kp in 1 .. i, blended the same way, no TPP label): in the
paper's recipe k > i always, so a history that has been through a point, which is what the
policy conditions on for the rest of an episode once it has passed one, is never seen in
training. The future referring action (k > i) is then drawn as usual.
"""
from __future__ import annotations

import numpy as np

from rev_core.actions import GRIPPER, TRANS, gripper_change_indices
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


def blend_point(fine: np.ndarray, c: int, point: np.ndarray, half_window: int,
                right_window: int | None = None) -> np.ndarray:
    """Move fine[c]'s translation to `point`, blending the displacement with smoothstep7.

    The window is clipped to the trajectory so the first and last actions never move.

    Args:
        fine: (N, 8) actions.
        c: fine index of the referring action, 0 < c < N - 1.
        point: (3,) new translation, m.
        half_window: fine steps before c (and after c unless right_window is given).
        right_window: fine steps after c, or None for half_window.

    Returns:
        (N, 8) blended copy with out[c, :3] == point exactly.
    """
    n = len(fine)
    if not 0 < c < n - 1:
        raise IndexError(f'blend index {c} must be inside 1..{n - 2}')
    right_window = half_window if right_window is None else right_window
    left, right = min(half_window, c), min(right_window, n - 1 - c)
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


def gripper_changes(fine: np.ndarray) -> np.ndarray:
    """Fine indices t where the binary gripper differs from t - 1 (a grasp or a release)."""
    return gripper_change_indices(np.asarray(fine)[:, GRIPPER])


def guarded_windows(fine: np.ndarray, i: int, n1: int, n2: int, half_window: int, guard: int) -> dict:
    """Referring slots k in i+1 .. N1-2 with their blend windows (left, right), shortened so
    that no window comes within `guard` fine steps of a gripper change: a synthetic referring
    action never drags the arm away from a grasp or a release while the fingers move. A slot
    whose shortened window would be under half the blend window on either side is left out.

    Args:
        fine: (N, 8) actions (gripper in column 7, 1 = closed).
        i: history/future split.
        n1, n2: anchors and actions per segment.
        half_window: blend half window, fine steps.
        guard: fine steps kept unblended on each side of a gripper change.

    Returns:
        {k: (left, right)} fine steps before and after c = k (N2 - 1).
    """
    changes = gripper_changes(fine)
    windows = {}
    for k in range(i + 1, n1 - 1):
        c = k * (n2 - 1)
        left = int(min([half_window] + [c - t - guard - 1 for t in changes if t <= c]))
        right = int(min([half_window] + [t - guard - c - 1 for t in changes if t > c]))
        if min(left, right) >= (half_window + 1) // 2:
            windows[k] = (left, right)
    return windows


def passed_point(rng: np.random.Generator, fine: np.ndarray, i: int, n2: int, cfg: RecipeConfig) -> np.ndarray:
    """With probability cfg.passed_point_prob (and i >= 1), `fine` blended through a perturbed
    point at a history slot kp in 1 .. i (fine index kp (N2 - 1)); else `fine` itself. Draws
    nothing from rng when the probability is 0, so the paper's recipe samples as before.

    Args:
        rng: random generator.
        fine: (N, 8) actions.
        i: history/future split (anchors 0 .. i are the history).
        n2: actions per segment.
        cfg: recipe configuration.

    Returns:
        (N, 8) actions.
    """
    if cfg.passed_point_prob <= 0 or i < 1 or rng.random() >= cfg.passed_point_prob:
        return fine
    return referring_action(rng, fine, int(rng.integers(1, i + 1)), n2, cfg)[0]


def referring_action(rng: np.random.Generator, fine: np.ndarray, k: int, n2: int, cfg: RecipeConfig,
                     left: int | None = None, right: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A synthetic referring action at anchor k: its translation perturbed (perturb_point) and
    blended into `fine` over (left, right) fine steps (default: the blend half window).

    Returns:
        ((N, 8) blended actions, (3,) the point).
    """
    c = k * (n2 - 1)
    point = perturb_point(rng, fine[c, TRANS], cfg)
    left = cfg.blend_half_window if left is None else left
    return blend_point(fine, c, point, left, right), point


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
    fine = passed_point(rng, fine, i, n2, cfg)
    if rng.random() >= cfg.perturb_prob:
        return fine, i, None, None
    left = right = cfg.blend_half_window
    allowed = set(cfg.referring_slots)
    if cfg.gripper_guard_steps > 0:
        windows = guarded_windows(fine, i, n1, n2, cfg.blend_half_window, cfg.gripper_guard_steps)
        windows = {k: w for k, w in windows.items() if not allowed or k in allowed}
        if not windows:
            return fine, i, None, None
        k = int(list(windows)[rng.integers(len(windows))])
        left, right = windows[k]
    elif allowed:
        slots = [k for k in range(i + 1, n1 - 1) if k in allowed]
        if not slots:
            return fine, i, None, None
        k = slots[int(rng.integers(len(slots)))]
    else:
        k = int(rng.integers(i + 1, n1 - 1))  # i+1 .. N1-2
    fine, point = referring_action(rng, fine, k, n2, cfg, left, right)
    return fine, i, k, point
