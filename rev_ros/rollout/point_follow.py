r"""Following a moving referring point with the targets around its anchor (beyond the paper).

A point's anchor k is planned where the point was expected to be when the arm gets there
(PolicyController's lead). A point seen only once before that plan (a point at slot 1: its
velocity was not known yet), or one that changes speed, has moved elsewhere by the time the
arm arrives. The targets around anchor k are therefore shifted when they are streamed, by

    offset = w * delta,  delta = p(t + lead_s) - anchor_k,  |delta| capped at max_offset_m,

p(t') the point predicted at t' from its last position and velocity (PointTrack), anchor_k the
planned translation of anchor k (the point as it was planned), lead_s the servo's lag behind
its targets. The weight w per target (follow_weights) rises with a smoothstep over the segment
that ends at anchor k and is 1 from the anchor target on (its dwell), falls with a smoothstep
over the segment that starts at anchor k, and is 0 elsewhere::

    segment      ... k-1 ---------- k (dwell) ---------- k+1 ...
    w            0 ......... / 1 1 1 1 1 \ ........... 0

so the stream stays continuous, the arm passes anchor k where the point is, and it is back on
the plan at anchor k + 1. A static point moves nothing: it has no velocity (PointTrack.where is
None) and its anchor translation is the point itself, inpainted exactly.

One object for both paths: PolicyController applies it in the in-process rollout
(`live_target`), policy_node's stream thread to every target it publishes.
"""
from collections import deque

import numpy as np

from rev_ros.rollout.target_stream import smoothstep


class PointTrack:
    """The positions a list of points was seen at, for its velocity and where it will be.

    Args:
        window_s: the velocity is taken over the positions of the last `window_s` s.
    """

    MIN_SPAN_S = 0.05  # a velocity needs positions at least this far apart in time

    def __init__(self, window_s: float = 0.5):
        self.window_s = float(window_s)
        self.seen = deque()  # (t s, (M, 3) points)

    def clear(self) -> None:
        self.seen.clear()

    def add(self, t: float, points) -> None:
        """Points (M, 3), m, seen at time t, s (any clock, the same for every call); M may be 0."""
        self.seen.append((float(t), np.asarray(points, dtype=float).reshape(-1, 3).copy()))
        while len(self.seen) > 2 and self.seen[-1][0] - self.seen[1][0] >= self.window_s:
            self.seen.popleft()

    def velocity(self) -> np.ndarray | None:
        """(M, 3) velocity, m/s, over the window (None: fewer than two positions, or < 50 ms apart)."""
        if len(self.seen) < 2:
            return None
        (t0, p0), (t1, p1) = self.seen[0], self.seen[-1]
        if t1 - t0 < self.MIN_SPAN_S or p0.shape != p1.shape:
            return None
        return (p1 - p0) / (t1 - t0)

    def where(self, j: int, t: float) -> np.ndarray | None:
        """Point j (3,) predicted at time t by constant velocity, or None without a velocity.
        It is extrapolated at most `window_s` past the last position seen (a point no longer
        reported is not carried on for ever)."""
        v = self.velocity()
        if v is None or j >= len(v) or not np.all(np.isfinite(v[j])):
            return None
        t_last, p_last = self.seen[-1]
        return p_last[j] + v[j] * min(float(t) - t_last, self.window_s)


def follow_weights(segment, poses) -> list:
    """Per streamed target of `segment`'s chunk, the points it follows: a tuple of
    (j, w, anchor_xyz (3,)) entries, () for none.

    Args:
        segment: the rev_core Segment the chunk was made from (i, ks, anchors (N1, >=3) m).
        poses: the chunk's target poses (L, 7) in order (after time scaling and dwell).
    """
    ks = list(getattr(segment, 'ks', None) or [])
    n = len(poses)
    out = [() for _ in range(n)]
    if not ks or n == 0:
        return out
    anchors = np.asarray(segment.anchors, dtype=float)
    last = np.asarray(poses[-1], dtype=float)
    arrive = next(m for m in range(n) if np.array_equal(np.asarray(poses[m], dtype=float), last))
    for j, k in enumerate(ks):
        if k is None:
            continue
        if k == segment.i + 1:
            ws = [1.0 if m >= arrive else smoothstep((m + 1) / (arrive + 1)) for m in range(n)]
        elif k == segment.i:
            ws = [1.0 - smoothstep((m + 1) / n) for m in range(n)]
        else:
            continue
        xyz = anchors[k, :3].copy()
        for m, w in enumerate(ws):
            if w > 0.0:
                out[m] = out[m] + ((j, w, xyz),)
    return out


def follow_offset(entries, track: PointTrack, t: float, lead_s: float, max_offset_m: float) -> np.ndarray | None:
    """The translation (3,) to add to a target with these follow entries, streamed at time t
    (s, the track's clock), or None when nothing moves it (module docstring)."""
    total = None
    for j, w, xyz in entries:
        p = track.where(j, t + lead_s)
        if p is None:
            continue
        delta = p - xyz
        norm = float(np.linalg.norm(delta))
        if norm > max_offset_m:
            delta = delta * (max_offset_m / norm)
        total = w * delta if total is None else total + w * delta
    return total


def shifted(pose7, offset) -> np.ndarray:
    """pose7 with its translation moved by offset (None: pose7 itself)."""
    if offset is None:
        return pose7
    out = np.array(pose7, dtype=float)
    out[:3] += offset
    return out
