"""Referring points that move during an episode, as `rev eval` feeds and scores them.

`MovingPoints` wraps a PolicyController and tells it where the points are at the rate a
tracker would; `moving_distance` is the closest approach to points that move.
"""
from __future__ import annotations

import numpy as np


class MovingPoints:
    """A controller whose referring points move, told where they are as a tracker at the
    control rate would tell policy_node: before every chunk the points are set to motion(t) for
    every `feed_dt_s` since the last chunk, up to now (t = s since the episode's first
    observation). A small move re-targets the same slots (RevPolicy.retarget_m); a jump bigger
    than that between two updates counts as a new point. Each update says when (simulated s),
    so the controller can lead the point (PolicyController, lead_moving_points). (Updating only once per chunk would
    make a point at 10 cm/s jump more than 5 cm across a time-scaled chunk.)

    Args:
        controller: a PolicyController.
        motion: t_s -> (M, 3) points in base_link, m.
        feed_dt_s: period of the position updates, s.
    """

    def __init__(self, controller, motion, feed_dt_s: float = 1.0 / 30.0):
        self.controller, self.motion, self.feed_dt_s = controller, motion, float(feed_dt_s)
        self._t0, self._fed = None, None

    def __getattr__(self, name):
        return getattr(self.controller, name)

    def reset(self, obs) -> None:
        self._t0, self._fed = float(obs.time_s), None
        self.controller.reset(obs)

    def next_chunk(self, obs):
        self._feed_until(float(obs.time_s))
        return self.controller.next_chunk(obs)

    def live_target(self, m: int, pose7, t_s: float):
        """Target m as issued at t_s, the points updated up to then (the tracker runs on while
        the chunk streams, as policy_node's does)."""
        live = getattr(self.controller, 'live_target', None)
        if live is None:
            return pose7
        self._feed_until(float(t_s))
        return live(m, pose7, t_s)

    def _feed_until(self, now: float) -> None:
        if self._t0 is None:
            self._t0 = now
        for ti in self._feed_times(now - self._t0):
            self.controller.set_referring_points(list(self.motion(ti)), t=self._t0 + ti)

    def _feed_times(self, t: float) -> np.ndarray:
        """Update times since the last fed one, every feed_dt_s, ending at t (s)."""
        start = t if self._fed is None else self._fed
        n = max(1, int(np.ceil((t - start) / self.feed_dt_s - 1e-9)))
        self._fed = t
        return np.linspace(start, t, n + 1)[1:] if t > start else np.array([t])


def moving_distance(tcp: np.ndarray, times: np.ndarray, motion) -> float:
    """Largest over the points of the closest approach min_t |tcp(t) - p_j(t)| (m).

    Args:
        tcp: (T, 3) tcp positions at the control rate, m.
        times: (T,) their times, s (the first one is the motion's t = 0).
        motion: t_s -> (M, 3) point positions.
    """
    t = np.asarray(times, dtype=float) - float(times[0])
    where = np.stack([np.asarray(motion(ti), dtype=float).reshape(-1, 3) for ti in t])  # (T, M, 3)
    return float(np.linalg.norm(where - np.asarray(tcp)[:, None, :], axis=2).min(axis=0).max())
