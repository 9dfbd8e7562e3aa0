"""FollowWatch: notices an arm that has stopped following its command.

A driver that refuses commands (a simulator holding the arm at its start pose until the command
comes close, a real arm disabled or stopped by its button) leaves the arm standing still while
the command goes on along the targets' path. Were the arm to take commands again later, it would
leap to wherever the command has got to. Like the path tolerance of ros2_control's
joint_trajectory_controller, which aborts the goal and holds, the servo then ramps the command
back to the measured joints.

The rule, per accepted measured state q (6,) rad against the command c (6,) rad at time t s:
the arm is *not following* once max|q - c| > far_rad has held for at least after_s while the
arm moved by at most still_rad (max over the joints) in that time. A lagging arm that moves
restarts the clock.

Example::

    watch = FollowWatch(far_rad=0.1)
    if watch.check(q_measured, q_command, now_s):
        ...  # ramp the command to q_measured
"""
import numpy as np


class FollowWatch:
    """See the module docstring.

    Args:
        far_rad: command-to-arm distance (largest joint) that counts as not followed, rad.
        still_rad: the arm moving less than this (largest joint) counts as standing still, rad.
        after_s: how long both must hold, s.
    """

    def __init__(self, far_rad: float, still_rad: float = 0.01, after_s: float = 1.0):
        self.far_rad, self.still_rad, self.after_s = float(far_rad), float(still_rad), float(after_s)
        self.reset()

    def reset(self) -> None:
        """Start over (after a resync, or while the arm follows)."""
        self._since = None  # time the current still-and-far window began, s
        self._q_start = None  # the measured joints then, rad

    def check(self, q_measured, q_command, now_s: float) -> bool:
        """True when the arm has not followed the command for after_s (the watch then restarts)."""
        q = np.asarray(q_measured, dtype=float)
        if float(np.max(np.abs(q - np.asarray(q_command, dtype=float)))) <= self.far_rad:
            self.reset()
            return False
        if self._since is None or float(np.max(np.abs(q - self._q_start))) > self.still_rad:
            self._since, self._q_start = float(now_s), q.copy()
            return False
        if float(now_s) - self._since < self.after_s:
            return False
        self.reset()
        return True
