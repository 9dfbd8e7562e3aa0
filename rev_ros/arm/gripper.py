"""Gripper command ramp: the commanded opening moves no faster than the fingers can.

The URDF gives each finger joint (joint7, joint8) a velocity limit of 0.05 m/s; both fingers
open together, so the total opening changes by at most 0.1 m/s (`robot.GRIPPER_MAX_SPEED_M_S`).
A new goal (a gripper command, a jump of the measured opening) never moves the command by more
than max_speed * dt per cycle::

    ramp = GripperRamp(dt=1 / 200)
    ramp.reset(measured_opening_m)
    ramp.set_goal(0.08)
    opening_m = ramp.update()         # once per cycle
"""
import numpy as np

from rev_ros.arm import robot


class GripperRamp:
    """Rate-limited gripper opening command, m.

    Args:
        dt: cycle time, s.
        max_speed_m_s: fastest change of the total opening, m/s.
    """

    def __init__(self, dt: float, max_speed_m_s: float = robot.GRIPPER_MAX_SPEED_M_S):
        if dt <= 0 or max_speed_m_s <= 0:
            raise ValueError('dt and max_speed_m_s must be positive')
        self.step = float(max_speed_m_s) * float(dt)
        self.opening = None  # None until reset (the first measured opening)
        self.goal = None
        self.held = False  # True: the opening stays where it is until hold(False) or a new goal

    def reset(self, opening_m: float) -> None:
        """Start at a measured opening (m, clipped to 0 .. 0.08); hold it, or ramp towards a goal
        set before the first reset."""
        self.opening = float(np.clip(opening_m, robot.GRIPPER_MIN_M, robot.GRIPPER_MAX_M))
        if self.goal is None:
            self.goal = self.opening

    def set_goal(self, opening_m: float) -> None:
        """New commanded opening (m, already validated); reached at max_speed."""
        self.goal = float(np.clip(opening_m, robot.GRIPPER_MIN_M, robot.GRIPPER_MAX_M))
        self.held = False

    def hold(self, held: bool) -> None:
        """Stop the ramp where it is (True) or let it go on towards the goal (False); a new goal
        (set_goal) also lets it go on."""
        self.held = bool(held)

    def update(self) -> float:
        """Advance one cycle; the opening to command, m (0.0 before any reset / goal)."""
        if self.opening is None:
            return 0.0
        if self.held:
            return self.opening
        self.opening += float(np.clip(self.goal - self.opening, -self.step, self.step))
        return self.opening
