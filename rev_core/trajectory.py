"""Fixed-length trajectory layout: fine actions, anchors and segments.

THE DEFINITION used everywhere in rev_core (0-based indices)::

    N = (N1 - 1) * (N2 - 1) + 1 fine actions, N1 anchors, N1 - 1 segments of N2 actions

    fine index   0   1 ...  N2-1  ... 2(N2-1) ...            (N1-1)(N2-1) = N-1
                 A0 .  . .  A1    . .  A2      ...            A_{N1-1}
                 |<- seg 0 ->|
                             |<- seg 1 ->|
                                           ...  |<- seg N1-2 ->|

    anchor j        = fine[j * (N2 - 1)]                  j = 0 .. N1-1
    segment i       = fine[i * (N2 - 1) : (i + 1) * (N2 - 1) + 1]   i = 0 .. N1-2
                      (N2 actions; first = anchor i, last = anchor i+1)

Consecutive segments share their end/start anchor, so concatenating segment 0 and the last
N2 - 1 actions of every later segment gives the N fine actions back.

Why not the paper's N = N1 + (N1 - 2) * N2: every row of its Table "Trajectory-Length
Allocation" satisfies that arithmetic (e.g. Door 54 = 6 + 4 * 12, Place Food
164 = 20 + 18 * 8), but the count does not add up with the structure the paper describes.
N1 anchors have N1 - 1 gaps, so N2 new actions per gap gives N1 + (N1 - 1) * N2 (Door: 66),
"N1 contiguous segments of length N2" gives N1 * N2 (Door: 72), and segments of N2 actions
ending on anchors give (N1 - 1) * (N2 - 1) + 1 (Door: 56); none of these equals 54, and the
formula leaves one gap without interpolated actions. We therefore use the last reading,
which is the one where the LDH inpaints both ends of each segment with its two anchors.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from rev_core.actions import GRIPPER, ROT, TRANS, binarize_gripper, make_continuous


def total_length(n1: int, n2: int) -> int:
    """N = (N1 - 1) * (N2 - 1) + 1."""
    return (n1 - 1) * (n2 - 1) + 1


def anchor_indices(n1: int, n2: int) -> np.ndarray:
    """(N1,) fine indices of the anchors, j * (N2 - 1)."""
    return np.arange(n1) * (n2 - 1)


def segment_indices(i: int, n2: int) -> np.ndarray:
    """(N2,) fine indices of segment i: i*(N2-1) .. (i+1)*(N2-1) inclusive."""
    return np.arange(n2) + i * (n2 - 1)


def anchors_of(fine: np.ndarray, n1: int, n2: int) -> np.ndarray:
    """Uniform down-sampling of a fine trajectory to its anchors.

    Args:
        fine: (N, D) fine actions, N = total_length(n1, n2).
        n1: anchors.
        n2: actions per segment.

    Returns:
        (N1, D) anchors.
    """
    _check_length(fine, n1, n2)
    return fine[anchor_indices(n1, n2)]


def segment_of(fine: np.ndarray, i: int, n1: int, n2: int) -> np.ndarray:
    """(N2, D) segment i of a (N, D) fine trajectory (0 <= i <= N1 - 2)."""
    _check_length(fine, n1, n2)
    if not 0 <= i <= n1 - 2:
        raise IndexError(f'segment index {i} outside 0..{n1 - 2}')
    return fine[segment_indices(i, n2)]


def segments_of(fine: np.ndarray, n1: int, n2: int) -> np.ndarray:
    """(N1 - 1, N2, D) all segments."""
    return np.stack([segment_of(fine, i, n1, n2) for i in range(n1 - 1)])


def join_segments(segments: np.ndarray) -> np.ndarray:
    """Inverse of `segments_of`: (S, N2, D) -> (S * (N2 - 1) + 1, D)."""
    parts = [segments[0]] + [s[1:] for s in segments[1:]]
    return np.concatenate(parts, axis=0)


def resample(times: np.ndarray, tcp: np.ndarray, gripper: np.ndarray, n: int) -> np.ndarray:
    """Resample a demonstration uniformly in time to n fine actions.

    Translation is linearly interpolated, rotation slerped, gripper sample-and-held
    (the latest recorded value at or before each new time).

    Args:
        times: (T,) strictly increasing stamps, s.
        tcp: (T, 7) poses x y z qx qy qz qw.
        gripper: (T,) binary gripper.
        n: number of output actions.

    Returns:
        (n, 8) actions; first and last equal the first and last recorded ones.
    """
    times = np.asarray(times, dtype=np.float64)
    if times.ndim != 1 or len(times) < 2 or np.any(np.diff(times) <= 0):
        raise ValueError('times must be (T,) strictly increasing with T >= 2')
    new_t = np.linspace(times[0], times[-1], n)
    out = np.empty((n, 8))
    for d in range(3):
        out[:, d] = np.interp(new_t, times, tcp[:, d])
    quats = make_continuous(tcp[:, 3:7])
    q = Slerp(times, Rotation.from_quat(quats))(new_t).as_quat()  # (n, 4)
    out[:, ROT] = make_continuous(-q if np.dot(q[0], quats[0]) < 0 else q)
    held = np.searchsorted(times, new_t, side='right') - 1
    out[:, GRIPPER] = binarize_gripper(np.asarray(gripper)[np.clip(held, 0, len(times) - 1)])
    out[0, TRANS], out[-1, TRANS] = tcp[0, :3], tcp[-1, :3]
    return out


def resampled_times(times: np.ndarray, n: int) -> np.ndarray:
    """(n,) stamps of `resample`'s output."""
    return np.linspace(times[0], times[-1], n)


def _check_length(fine: np.ndarray, n1: int, n2: int) -> None:
    if len(fine) != total_length(n1, n2):
        raise ValueError(f'fine trajectory has {len(fine)} actions, expected '
                         f'(N1-1)*(N2-1)+1 = {total_length(n1, n2)}')
