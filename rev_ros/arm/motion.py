"""Jerk-limited joint motion on Ruckig: online trajectory generation towards a streamed goal.

The community edition of Ruckig ignores position limits, so `JointTrajectoryGenerator` keeps its
own invariant: after every cycle the arm can still brake to standstill inside the joint limits.
Each cycle it computes the next state towards the goal, checks (with a second, braking-only
Ruckig calculation) that braking from that state stays inside the limits, and otherwise brakes
from the current state instead. Outputs are therefore within the limits without clamping spikes;
a final clip only removes floating-point residue (< 1e-9 rad).

Example (one cycle, as in ruckig's `01_position.py`)::

    gen = JointTrajectoryGenerator(load_motion_limits(), lower, upper, dt=1 / 200)
    gen.reset(q_measured)
    gen.set_target(q_goal)
    q, qd, qdd = gen.update()
"""
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from ruckig import (ControlInterface, InputParameter, OutputParameter, Result, Ruckig, RuckigError,
                    Synchronization, Trajectory)

from rev_ros.paths import config_path

MOTION_LIMITS_FILE = 'motion_limits.yaml'
_FLOAT_RESIDUE = 1e-9  # rad: clipping tolerance for floating-point residue only
_RUNNING = (Result.Working, Result.Finished)
_BRAKE_SAMPLES = 9  # points checked along a braking trajectory (incl. its end)


@dataclass
class MotionLimits:
    """Per-joint kinematic limits of the commanded stream (config/motion_limits.yaml is generated
    from them by `rev config dump`).

    Args:
        max_velocity: (6,) joint1..joint6 speed limits, rad/s, below the URDF's velocity limits for a
            calm, realistic arm.
        max_acceleration: (6,) rad/s^2; with max_jerk the arm reaches full speed smoothly, without jolts.
        max_jerk: (6,) rad/s^3.
        position_margin: kept free inside each joint limit for commanded positions, rad.
    """

    max_velocity: tuple = (1.5, 1.5, 1.5, 2.0, 2.0, 2.5)
    max_acceleration: tuple = (6.0, 6.0, 6.0, 6.0, 6.0, 6.0)
    max_jerk: tuple = (60.0, 60.0, 60.0, 60.0, 60.0, 60.0)
    position_margin: float = 0.01

    def __post_init__(self):
        self.max_velocity = tuple(float(v) for v in self.max_velocity)
        self.max_acceleration = tuple(float(v) for v in self.max_acceleration)
        self.max_jerk = tuple(float(v) for v in self.max_jerk)
        sizes = {len(self.max_velocity), len(self.max_acceleration), len(self.max_jerk)}
        if len(sizes) != 1:
            raise ValueError(f'motion limits must all have one length, got {sizes}')
        for name in ('max_velocity', 'max_acceleration', 'max_jerk'):
            if min(getattr(self, name)) <= 0.0:
                raise ValueError(f'{name} must be positive: {getattr(self, name)}')
        if self.position_margin < 0.0:
            raise ValueError('position_margin must be >= 0')

    @property
    def dof(self) -> int:
        """Number of joints these limits describe."""
        return len(self.max_velocity)


def load_motion_limits(path=None) -> MotionLimits:
    """Read MotionLimits from a YAML file (default: config/motion_limits.yaml).

    Args:
        path: YAML file; a bare name is looked up under config/.

    Returns:
        The validated MotionLimits.
    """
    path = Path(path) if path else config_path(MOTION_LIMITS_FILE)
    if not path.is_absolute() and not path.exists():
        path = config_path(str(path))
    with open(path) as f:
        return MotionLimits(**yaml.safe_load(f))


def braking_travel_bound(qd, qdd, max_acceleration, max_jerk) -> np.ndarray:
    """Upper bound on how far each joint travels (either way) while braking to standstill.

    The worst case first ramps the acceleration |qdd| down to 0 at the jerk limit (time
    |qdd|/j, gaining at most qdd^2/(2j) of speed), then brakes from the speed reached with a
    jerk-limited profile, which is the acceleration-limited one (v^2/(2a)) delayed by at most a/j.
    The same ramp bounds any travel against the velocity's sign. Used to skip the exact braking
    check far from the joint limits; it may overestimate, never underestimate.

    Args:
        qd: (dof,) rad/s.
        qdd: (dof,) rad/s^2.
        max_acceleration: (dof,) rad/s^2, > 0.
        max_jerk: (dof,) rad/s^3, > 0.

    Returns:
        (dof,) rad, >= 0.
    """
    v, a0 = np.abs(np.asarray(qd, float)), np.abs(np.asarray(qdd, float))
    a, j = np.asarray(max_acceleration, float), np.asarray(max_jerk, float)
    ramp_t = a0 / j
    v1 = v + a0 * a0 / (2.0 * j)
    return v1 * ramp_t + v1 * v1 / (2.0 * a) + v1 * a / j + a0 * ramp_t * ramp_t


class JointTrajectoryGenerator:
    """Online jerk-limited trajectory generator for `dof` joints, one `update()` per cycle.

    Args:
        limits: velocity / acceleration / jerk limits.
        lower: (dof,) joint lower limits, rad.
        upper: (dof,) joint upper limits, rad.
        dt: cycle time, s.
    """

    def __init__(self, limits: MotionLimits, lower, upper, dt: float):
        self.dof = limits.dof
        self.dt = float(dt)
        self.limits = limits
        self.lower = np.asarray(lower, dtype=float) + limits.position_margin
        self.upper = np.asarray(upper, dtype=float) - limits.position_margin
        self._otg = Ruckig(self.dof, self.dt)
        self._inp = self._make_input()
        self._out = OutputParameter(self.dof)
        self._brake_inp = self._make_input()
        self._brake_inp.control_interface = ControlInterface.Velocity
        self._brake_inp.synchronization = Synchronization.No
        self._brake_otg = Ruckig(self.dof)
        self._brake_traj = Trajectory(self.dof)
        self._zero = [0.0] * self.dof
        self._acc = np.asarray(limits.max_acceleration)
        self._jerk = np.asarray(limits.max_jerk)
        self.q = np.zeros(self.dof)
        self.qd = np.zeros(self.dof)
        self.qdd = np.zeros(self.dof)
        self.stopping = True
        self.braking_for_limits = False

    def _make_input(self) -> InputParameter:
        inp = InputParameter(self.dof)
        inp.max_velocity = list(self.limits.max_velocity)
        inp.max_acceleration = list(self.limits.max_acceleration)
        inp.max_jerk = list(self.limits.max_jerk)
        inp.current_position = [0.0] * self.dof
        inp.current_velocity = [0.0] * self.dof
        inp.current_acceleration = [0.0] * self.dof
        inp.target_position = [0.0] * self.dof
        inp.target_velocity = [0.0] * self.dof
        return inp

    def reset(self, q, qd=None, qdd=None) -> None:
        """Restart from a measured state; the goal becomes holding q.

        Args:
            q: (dof,) rad, clipped into the limits.
            qd: (dof,) rad/s or None for rest.
            qdd: (dof,) rad/s^2 or None for rest.
        """
        self.q = np.clip(np.asarray(q, dtype=float), self.lower, self.upper)
        self.qd = np.zeros(self.dof) if qd is None else np.asarray(qd, dtype=float).copy()
        self.qdd = np.zeros(self.dof) if qdd is None else np.asarray(qdd, dtype=float).copy()
        self._write_current(self._inp, self.q, self.qd, self.qdd)
        self._inp.control_interface = ControlInterface.Position
        self._inp.target_position = self.q.tolist()
        self._inp.target_velocity = self._zero
        self.stopping = True

    def set_target(self, q_goal, qd_goal=None) -> None:
        """Move towards a new goal (clipped into the limits); velocity at the goal 0 or given.

        Args:
            q_goal: (dof,) rad.
            qd_goal: (dof,) rad/s at the goal, clipped to the velocity limits; None for 0.
        """
        goal = np.clip(np.asarray(q_goal, dtype=float), self.lower, self.upper)
        vmax = np.asarray(self.limits.max_velocity)
        vel = np.zeros(self.dof) if qd_goal is None else np.clip(qd_goal, -vmax, vmax)
        # no velocity at a goal from which braking would run past a limit
        reach = braking_travel_bound(vel, np.zeros(self.dof), self._acc, self._jerk)
        vel[((vel > 0) & (goal + reach > self.upper)) | ((vel < 0) & (goal - reach < self.lower))] = 0.0
        self._inp.control_interface = ControlInterface.Position
        self._inp.target_position = goal.tolist()
        self._inp.target_velocity = vel.tolist()
        self.stopping = False

    def stop(self) -> None:
        """Decelerate to standstill within the limits (Ruckig velocity interface, target 0)."""
        self._inp.control_interface = ControlInterface.Velocity
        self._inp.target_velocity = self._zero
        self._inp.target_acceleration = self._zero
        self.stopping = True

    @property
    def at_rest(self) -> bool:
        """True when velocity and acceleration are (numerically) zero."""
        return bool(np.all(np.abs(self.qd) < 1e-6) and np.all(np.abs(self.qdd) < 1e-5))

    def update(self):
        """Advance one cycle.

        Returns:
            (q, qd, qdd): each (dof,) in rad, rad/s, rad/s^2; copies.
        """
        result = _ruckig_call(self._otg.update, self._inp, self._out)
        if result not in _RUNNING:
            self.stop()  # a goal Ruckig cannot reach (e.g. bad input): brake instead
            result = _ruckig_call(self._otg.update, self._inp, self._out)
        q, qd, qdd = (np.asarray(self._out.new_position), np.asarray(self._out.new_velocity),
                      np.asarray(self._out.new_acceleration))
        self.braking_for_limits = (result not in _RUNNING
                                   or not self._can_brake_within_limits(q, qd, qdd))
        if self.braking_for_limits:
            q, qd, qdd = self._brake_step()
        else:
            self._out.pass_to_input(self._inp)
        if result == Result.Finished and np.any(np.asarray(self._inp.target_velocity) != 0.0):
            self.stop()  # arrived with a feed-forward velocity and no newer goal: brake
        self.q = np.clip(q, self.lower - _FLOAT_RESIDUE, self.upper + _FLOAT_RESIDUE)
        self.qd, self.qdd = qd.copy(), qdd.copy()
        return self.q.copy(), self.qd.copy(), self.qdd.copy()

    def _can_brake_within_limits(self, q, qd, qdd) -> bool:
        """True when braking from (q, qd, qdd) to standstill stays inside the joint limits.

        A closed-form bound on the braking travel settles the common case (far from every limit);
        only near a limit is the braking trajectory computed with Ruckig and sampled.
        """
        reach = braking_travel_bound(qd, qdd, self._acc, self._jerk)
        if np.all(q - reach > self.lower) and np.all(q + reach < self.upper):
            return True
        self._write_current(self._brake_inp, q, qd, qdd)
        self._brake_inp.target_velocity = self._zero
        self._brake_inp.target_acceleration = self._zero
        if _ruckig_call(self._brake_otg.calculate, self._brake_inp, self._brake_traj) not in _RUNNING:
            return False
        # Ruckig's position_extrema are unreliable for the velocity interface: sample instead.
        duration = self._brake_traj.duration
        for t in np.linspace(0.0, duration, _BRAKE_SAMPLES)[1:]:
            p = np.asarray(self._brake_traj.at_time(float(t))[0])
            if np.any(p < self.lower - _FLOAT_RESIDUE) or np.any(p > self.upper + _FLOAT_RESIDUE):
                return False
        return True

    def _fallback_brake_step(self):
        """One cycle of braking without Ruckig (its calculation failed): each joint's speed falls
        by at most max_acceleration * dt, the acceleration within its limit (jerk unbounded)."""
        dv = np.clip(-self.qd, -self._acc * self.dt, self._acc * self.dt)
        qd = self.qd + dv
        q = self.q + 0.5 * (self.qd + qd) * self.dt
        qdd = dv / self.dt
        self._write_current(self._inp, q, qd, qdd)
        return q, qd, qdd

    def _brake_step(self):
        """One cycle of braking from the current (safe) state; keeps the goal for later."""
        self._write_current(self._brake_inp, self.q, self.qd, self.qdd)
        self._brake_inp.target_velocity = self._zero
        if _ruckig_call(self._brake_otg.calculate, self._brake_inp, self._brake_traj) not in _RUNNING:
            return self._fallback_brake_step()
        t = min(self.dt, self._brake_traj.duration)
        q, qd, qdd, _ = self._brake_traj.at_time(t, return_section=True)
        q, qd, qdd = np.asarray(q), np.asarray(qd), np.asarray(qdd)
        if t < self.dt:  # standstill reached inside this cycle
            qd, qdd = np.zeros(self.dof), np.zeros(self.dof)
        self._write_current(self._inp, q, qd, qdd)
        return q, qd, qdd

    @staticmethod
    def _write_current(inp, q, qd, qdd) -> None:
        inp.current_position = list(q)
        inp.current_velocity = list(qd)
        inp.current_acceleration = list(qdd)


def _ruckig_call(fn, *args):
    """fn(*args) for a Ruckig update / calculate, with a RuckigError (raised on some numerical
    edge cases: 'error in step 2 ... for t sync', a tiny move of a joint held at its limit while
    another decelerates) returned as Result.Error, so the caller brakes instead of dying."""
    try:
        return fn(*args)
    except RuckigError:
        return Result.Error
