"""Cartesian servo of the PiPER tcp: validated pose targets -> IK -> jerk-limited joint stream.

`ArmServo` holds no rclpy; `ik_node` and the in-process rollout drive it the same way::

    servo = ArmServo(ServoConfig(rate_hz=240), kin)
    servo.reset(q_measured)
    verdict = servo.set_target(position, quat_xyzw, stamp_s)     # whenever a target arrives
    cmd = servo.update(now_s)                                    # once per cycle, at rate_hz

Status codes (in the spirit of MoveIt Servo), reported in `ServoCommand.status`:

| status                  | meaning                                                          |
|-------------------------|------------------------------------------------------------------|
| ok                      | tracking the latest accepted target                              |
| joint_bound             | the IK goal sits at a joint limit (margin-shrunk)                |
| near_singularity        | the IK goal is close to a singular configuration (damped)        |
| unreachable             | target out of reach: moving to the closest reachable pose        |
| invalid_input           | last target rejected: NaN/inf, zero quaternion or wrong frame    |
| out_of_workspace        | last target rejected: outside the workspace box                  |
| stale_target_stopping   | no fresh target for target_timeout_s: braking within the limits  |
| holding                 | at rest after a stop (or before the first target)                |
| resyncing               | measured joints moved away while holding (reset, restart, pushed |
|                         | arm), resumed after a gap away from the command, or stood still  |
|                         | 1 s away from it (FollowWatch: the driver is not taking it): the |
|                         | command ramps to them from the last command, limited             |

Measured joints go through `observe_joints(q, now_s)`: a `JointStateGate` rejects states the
arm cannot have reached (NaN, beyond the limits, faster than the URDF speeds) and confirms real
discontinuities; the command itself never jumps, it ramps (Ruckig, from the commanded state).
"""
from dataclasses import dataclass

import numpy as np

from rev_ros.arm import robot
from rev_ros.arm.follow_watch import FollowWatch
from rev_ros.arm.ik_solver import IkConfig, IkSolver
from rev_ros.arm.joint_gate import GateVerdict, JointStateGate
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.arm.motion import MOTION_LIMITS_FILE, JointTrajectoryGenerator, load_motion_limits

STATUS_OK = 'ok'
STATUS_STALE_STOPPING = 'stale_target_stopping'
STATUS_HOLDING = 'holding'
STATUS_JOINT_BOUND = 'joint_bound'
STATUS_NEAR_SINGULARITY = 'near_singularity'
STATUS_UNREACHABLE = 'unreachable'
STATUS_INVALID_INPUT = 'invalid_input'
STATUS_OUT_OF_WORKSPACE = 'out_of_workspace'
STATUS_RESYNCING = 'resyncing'
STATE_GAP_S = 0.5  # joint states resuming after a longer silence are checked against the command
# ... and a command farther than this from them is ramped to them: a driver that restarted either holds
# the arm where it is until the command comes close (sim_bridge's reset_capture_rad, 0.05 rad) or
# moves it to the command at once; neither may meet a command that is off by resync_threshold_rad
STATE_GAP_RESYNC_RAD = 0.02
STATUSES = (STATUS_OK, STATUS_STALE_STOPPING, STATUS_HOLDING, STATUS_JOINT_BOUND,
            STATUS_NEAR_SINGULARITY, STATUS_UNREACHABLE, STATUS_INVALID_INPUT,
            STATUS_OUT_OF_WORKSPACE, STATUS_RESYNCING)
REJECTED = (STATUS_INVALID_INPUT, STATUS_OUT_OF_WORKSPACE)
SHOULDER_POSITION = np.array([0.0, 0.0, 0.123])  # m, joint2 axis height above base_link
# Accepted quaternion norms: outside, the input is garbage (and the norm of components above
# ~1.3e154 overflows to inf, which turned the quaternion into NaN and killed the IK).
QUATERNION_NORM_RANGE = (1e-6, 1e6)


@dataclass
class ServoConfig:
    """Servo parameters.

    Args:
        rate_hz: update() rate; the generator's cycle time is 1 / rate_hz.
        target_timeout_s: a target older than this is stale: brake and hold.
        frame: the only accepted target frame.
        workspace_min: (3,) lower corner of the accepted target box in base_link, m.
        workspace_max: (3,) upper corner, m (box: x -0.6..0.7, y -0.7..0.7, z 0..0.75 covers
            the whole reach of the tool around the shoulder, minus the table below z = 0).
        reach_radius_m: targets farther than this from the shoulder are reported unreachable
            without changing how they are solved (closest reachable pose).
        limits_file: motion limits YAML (bare names are looked up under config/).
        velocity_feedforward: pass the goal's finite-difference velocity to the generator
            (smoother tracking of streamed targets); 0 when False.
        feedforward_scale: fraction of the joint velocity limits the feed-forward may use.
        resync_threshold_rad: while holding, measured joints farther than this from the
            command (after the gate accepted them) make the command ramp to them; so do joints
            that stand still this far from a moving command for 1 s (FollowWatch).
    """

    rate_hz: float = 200.0
    target_timeout_s: float = 0.2
    frame: str = robot.BASE_FRAME
    workspace_min: tuple = (-0.6, -0.7, 0.0)
    workspace_max: tuple = (0.7, 0.7, 0.75)
    reach_radius_m: float = 0.75
    limits_file: str = MOTION_LIMITS_FILE
    velocity_feedforward: bool = False
    feedforward_scale: float = 0.5
    resync_threshold_rad: float = 0.1

    def __post_init__(self):
        if self.rate_hz <= 0 or self.target_timeout_s <= 0:
            raise ValueError('rate_hz and target_timeout_s must be positive')
        if np.any(np.asarray(self.workspace_min) >= np.asarray(self.workspace_max)):
            raise ValueError('workspace_min must be below workspace_max on every axis')

    @property
    def dt(self) -> float:
        """Cycle time, s."""
        return 1.0 / self.rate_hz


@dataclass
class TargetVerdict:
    """What set_target did with a target.

    Args:
        accepted: True when the target became the new goal.
        status: one of STATUSES.
        message: human-readable detail.
    """

    accepted: bool
    status: str
    message: str = ''


@dataclass
class ServoCommand:
    """One cycle of the commanded joint stream.

    Args:
        q: (6,) joint positions, rad.
        qd: (6,) joint velocities, rad/s.
        qdd: (6,) joint accelerations, rad/s^2.
        status: one of STATUSES.
        status_message: human-readable detail.
        source_lost: True from source_lost() until the next accepted target (the target
            streamer is gone: braking, then holding); ik_node stops the gripper too.
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    status: str
    status_message: str = ''
    source_lost: bool = False


def _as_float(value) -> float:
    """value as a float, NaN when it is not a number."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return float('nan')


def robust_norm(values) -> float:
    """Euclidean norm of a finite vector that cannot overflow (scaled by its largest entry)."""
    values = np.asarray(values, dtype=float)
    scale = float(np.max(np.abs(values))) if values.size else 0.0
    return 0.0 if scale == 0.0 else scale * float(np.linalg.norm(values / scale))


def clamp_gripper(opening_m: float) -> float:
    """Gripper opening clipped to 0 .. 0.08 m; NaN/inf -> ValueError."""
    value = float(opening_m)
    if not np.isfinite(value):
        raise ValueError(f'gripper opening must be finite, got {opening_m!r}')
    return float(np.clip(value, robot.GRIPPER_MIN_M, robot.GRIPPER_MAX_M))


class ArmServo:
    """Turns a stream of tcp pose targets into safe joint commands.

    Args:
        cfg: servo parameters.
        kin: the PiPER model (a new one when None).
        ik_cfg: IK parameters (defaults when None).
    """

    def __init__(self, cfg: ServoConfig = None, kin: PiperKinematics = None, ik_cfg: IkConfig = None):
        self.cfg = cfg or ServoConfig()
        self.kin = kin or PiperKinematics()
        self.ik = IkSolver(self.kin, ik_cfg or IkConfig())
        self.limits = load_motion_limits(self.cfg.limits_file)
        self.generator = JointTrajectoryGenerator(self.limits, self.kin.lower, self.kin.upper,
                                                  self.cfg.dt)
        self._ws_min = np.asarray(self.cfg.workspace_min, dtype=float)
        self._ws_max = np.asarray(self.cfg.workspace_max, dtype=float)
        self._vff_max = self.cfg.feedforward_scale * np.asarray(self.limits.max_velocity)
        self.gate = JointStateGate(self.kin.lower, self.kin.upper, robot.ARM_MAX_VELOCITY)
        self.follow = FollowWatch(self.cfg.resync_threshold_rad)
        self.started = False  # True once observe_joints() (or reset()) gave a start state
        self._last_state_s = None  # receive time of the last accepted joint state, s
        self.reset(robot.HOME_Q)
        self.started = False

    LIVE_FIELDS = ('target_timeout_s', 'workspace_min', 'workspace_max', 'reach_radius_m', 'resync_threshold_rad')

    def reconfigure(self, cfg: ServoConfig) -> None:
        """Take the fields of `cfg` that may change while running (LIVE_FIELDS); the rest (rate,
        limits file, frame) are fixed at construction.

        Raises:
            ValueError: `cfg` differs from the current config in a field that is not live.
        """
        fixed = [f for f in ('rate_hz', 'limits_file', 'frame') if getattr(cfg, f) != getattr(self.cfg, f)]
        if fixed:
            raise ValueError(f'{", ".join(fixed)} cannot change while the servo runs')
        self.cfg = cfg
        self._ws_min = np.asarray(cfg.workspace_min, dtype=float)
        self._ws_max = np.asarray(cfg.workspace_max, dtype=float)
        self.follow.far_rad = float(cfg.resync_threshold_rad)

    def reset(self, q_measured) -> None:
        """Restart at rest from measured joints (6,) rad; forget any target.

        This is a jump of the command to q_measured: use it only when nothing was commanded
        yet (start-up); later discontinuities go through observe_joints() / resync().
        """
        self.started = True
        self.resyncing = False
        self._resync_message = ''
        self.follow.reset()
        self.generator.reset(q_measured)
        self.q_goal = self.generator.q.copy()
        self.last_stamp = None
        self._goal_stamp = None
        self._source_lost = None
        self.status, self.message = STATUS_HOLDING, 'no target yet'
        self.last_ik = None
        self._rejected = None  # (status, message, stamp_s) of the latest rejected target

    @property
    def has_target(self) -> bool:
        """True once a target was accepted since the last reset."""
        return self.last_stamp is not None

    def set_target(self, position, quat_xyzw=None, stamp_s: float = 0.0,
                   frame_id: str = robot.BASE_FRAME) -> TargetVerdict:
        """Validate a tcp target, solve IK (warm start) and hand the joint goal to the generator.

        Args:
            position: (3,) tcp position in frame_id, m; or a (7,) pose x y z qx qy qz qw
                with quat_xyzw None (the INTERFACES.md form `set_target(pose7, stamp_s)`).
            quat_xyzw: (4,) orientation (normalised here).
            stamp_s: target time stamp, s (same clock as update's now_s).
            frame_id: frame of the target; must equal cfg.frame.

        Returns:
            TargetVerdict; rejected targets leave the current goal untouched.
        """
        try:
            p, quat = self._parse(position, quat_xyzw, stamp_s, frame_id)
        except (TypeError, ValueError) as err:
            return self._reject(STATUS_INVALID_INPUT, str(err), _as_float(stamp_s))
        if np.any(p < self._ws_min) or np.any(p > self._ws_max):  # said even while resyncing
            return self._reject(STATUS_OUT_OF_WORKSPACE,
                                f'target {np.round(p, 3).tolist()} outside workspace box '
                                f'{self._ws_min.tolist()}..{self._ws_max.tolist()}',
                                float(stamp_s))
        if self.resyncing:  # align with the measured arm first; the stream's next target is taken after
            return TargetVerdict(False, STATUS_RESYNCING, 'target deferred: the command is still ramping to '
                                                          'the measured joints')
        try:
            result = self.ik.solve(p, quat, self.q_goal)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError) as err:  # never reached
            return self._reject(STATUS_INVALID_INPUT, f'IK failed: {err}', float(stamp_s))
        if not np.all(np.isfinite(result.q)):
            return self._reject(STATUS_INVALID_INPUT, 'IK returned NaN', float(stamp_s))
        self.resyncing = False
        self._hand_goal(result.q, float(stamp_s))
        self.last_ik = result
        self._rejected = None
        self.status, self.message = self._ik_status(result, p)
        return TargetVerdict(True, self.status, self.message)

    def _parse(self, position, quat_xyzw, stamp_s, frame_id):
        """Checked (3,) position and unit (4,) quaternion, or ValueError."""
        if frame_id != self.cfg.frame:
            raise ValueError(f"target frame '{frame_id}' is not '{self.cfg.frame}'")
        values = np.asarray(position, dtype=float).ravel()
        if quat_xyzw is None:
            if values.size != 7:
                raise ValueError(f'pose must have 7 values, got {values.size}')
            values, quat_xyzw = values[:3], values[3:]
        quat = np.asarray(quat_xyzw, dtype=float).ravel()
        if values.size != 3 or quat.size != 4:
            raise ValueError(f'need position (3,) and quaternion (4,), got {values.size}, {quat.size}')
        if not (np.all(np.isfinite(values)) and np.all(np.isfinite(quat))
                and np.isfinite(_as_float(stamp_s))):
            raise ValueError('target contains NaN or inf')
        norm = robust_norm(quat)
        low, high = QUATERNION_NORM_RANGE
        if norm < low:
            raise ValueError('quaternion has zero length')
        if norm > high:
            raise ValueError(f'quaternion norm {norm:.3g} is above {high:g}: not an orientation')
        return values, quat / norm

    def _reject(self, status: str, message: str, stamp_s: float) -> TargetVerdict:
        self.status, self.message = status, message
        self._rejected = (status, message, stamp_s if np.isfinite(stamp_s) else None)
        return TargetVerdict(False, status, message)

    def _hand_goal(self, q_goal, stamp_s: float) -> None:
        """Give the generator a new goal, with a finite-difference feed-forward velocity."""
        velocity = None
        if self.cfg.velocity_feedforward and self._goal_stamp is not None:
            dt = stamp_s - self._goal_stamp
            if 0.0 < dt <= self.cfg.target_timeout_s:
                velocity = np.clip((q_goal - self.q_goal) / dt, -self._vff_max, self._vff_max)
        self.generator.set_target(q_goal, velocity)
        self.q_goal = np.asarray(q_goal, dtype=float).copy()
        self._goal_stamp = stamp_s
        self.last_stamp = stamp_s
        self._source_lost = None

    def _ik_status(self, result, p):
        dist = float(np.linalg.norm(p - SHOULDER_POSITION))
        if not result.reachable or dist > self.cfg.reach_radius_m:
            return STATUS_UNREACHABLE, (
                f'closest reachable pose: {1000 * result.position_error_m:.1f} mm, '
                f'{np.degrees(result.rotation_error_rad):.1f} deg off')
        if result.at_joint_limit:
            return STATUS_JOINT_BOUND, 'IK goal at a joint limit'
        if result.near_singularity:
            return STATUS_NEAR_SINGULARITY, 'IK goal near a singularity (damped)'
        return STATUS_OK, ''

    def update(self, now_s) -> ServoCommand:
        """Advance one cycle (call at cfg.rate_hz). The servo integrates its own jerk-limited
        state, so it takes no measured joints; reset() resyncs it to them.

        Args:
            now_s: current time, s (same clock as the target stamps).

        Returns:
            ServoCommand for this cycle.
        """
        now_s = float(now_s)
        stale = (self.last_stamp is None or now_s - self.last_stamp > self.cfg.target_timeout_s
                 or self._source_lost is not None)
        if stale and not self.resyncing and not self.generator.stopping:
            self.generator.stop()
        q, qd, qdd = self.generator.update()
        if self.resyncing and self.generator.at_rest:
            if np.allclose(q, self.q_goal, atol=1e-6):
                self.resyncing = False
            elif self.generator.stopping:  # the ramp was braked (a failed Ruckig cycle): on from rest
                self.generator.set_target(self.q_goal)
        status, message = self._cycle_status(stale, now_s)
        return ServoCommand(q, qd, qdd, status, message, source_lost=self._source_lost is not None)

    def _cycle_status(self, stale: bool, now_s: float):
        """Status of this cycle: tracking status, else braking, else a recent rejection, else holding."""
        if self.resyncing:
            return STATUS_RESYNCING, self.resync_message
        if not stale:
            return self.status, self.message
        age = '' if self.last_stamp is None else f' (last target {now_s - self.last_stamp:.2f} s ago)'
        if not self.generator.at_rest:
            if self._source_lost is not None:
                return STATUS_STALE_STOPPING, f'{self._source_lost}{age}, braking'
            return STATUS_STALE_STOPPING, (f'target stream stale: no target for more than '
                                           f'{self.cfg.target_timeout_s} s{age}, braking')
        rejected = self._rejected
        if rejected and rejected[2] is not None and now_s - rejected[2] <= self.cfg.target_timeout_s:
            return rejected[0], rejected[1]
        if not self.has_target:
            return STATUS_HOLDING, 'no target yet'
        if self._source_lost is not None:
            return STATUS_HOLDING, f'holding position: {self._source_lost}{age}'
        return STATUS_HOLDING, f'holding position: target stream stale{age}'

    # ---- measured joints ------------------------------------------------------------------------
    def observe_joints(self, q_measured, now_s: float) -> GateVerdict:
        """Pass one measured joint state (6,) rad through the plausibility gate.

        The first confirmed state starts the servo there (reset); later, while holding at rest,
        a confirmed state farther than resync_threshold_rad from the command starts a ramp
        (resync). Rejected states change nothing.

        Args:
            q_measured: (6,) measured joint positions, rad.
            now_s: receive time, s.

        Returns:
            The gate's verdict (accepted, jumped, reason).
        """
        verdict = self.gate.check(q_measured, float(now_s))
        if not verdict.accepted:
            return verdict
        q = np.asarray(q_measured, dtype=float)
        gap = self._last_state_s is not None and float(now_s) - self._last_state_s > STATE_GAP_S
        self._last_state_s = float(now_s)
        if not self.started:
            self.reset(q)
        elif self._holding_far_from(q) or (gap and self._command_far_from(q)):
            reason = verdict.reason or ('joint states resumed after a gap, away from the command' if gap
                                        else 'measured joints moved away while holding')
            self.resync(q, reason)
        elif not self.resyncing and self.follow.check(q, self.generator.q, now_s):
            self.resync(q, f'the arm has stood still for {self.follow.after_s:.1f} s more than '
                           f'{self.follow.far_rad:.2f} rad from the command (the driver is not taking it)')
        return verdict

    def _command_far_from(self, q) -> bool:
        """For joint states resuming after more than STATE_GAP_S (a driver or simulator restarted
        under a moving command): the command is farther than STATE_GAP_RESYNC_RAD (or
        resync_threshold_rad, if smaller) from the arm. A confirmed jump while tracking without
        such a gap does not resync: the real stream never stopped, so it is more likely forged,
        and the targets already drive the arm."""
        threshold = min(self.cfg.resync_threshold_rad, STATE_GAP_RESYNC_RAD)
        return not self.resyncing and float(np.max(np.abs(q - self.generator.q))) > threshold

    def _holding_far_from(self, q) -> bool:
        gen = self.generator
        return (not self.resyncing and gen.stopping and gen.at_rest
                and float(np.max(np.abs(q - gen.q))) > self.cfg.resync_threshold_rad)

    def source_lost(self, reason: str) -> None:
        """The target stream's publisher is gone (a node learned it from DDS liveliness): brake
        at the next cycle within the limits instead of waiting out target_timeout_s, and say
        `reason` while braking; the next accepted target resumes tracking."""
        if self.last_stamp is not None:
            self._source_lost = str(reason)

    @property
    def resync_message(self) -> str:
        """Why and how far the last resync ramps the command ('' before any)."""
        return self._resync_message

    def resync(self, q_measured, reason: str = 'resync') -> None:
        """Ramp the command from its current state to measured joints (6,) rad within the limits;
        forget the target. Targets are deferred until the ramp is there (set_target answers
        'resyncing'), so the arm is commanded from where it is, never back to the old pose."""
        q = np.clip(np.asarray(q_measured, dtype=float), self.generator.lower, self.generator.upper)
        self.follow.reset()
        self.generator.set_target(q)
        self.q_goal = q.copy()
        self.last_stamp = self._goal_stamp = None
        self.resyncing = True
        jump = float(np.max(np.abs(q - self.generator.q)))
        self._resync_message = f'{reason}: ramping the command {jump:.3f} rad to the measured joints'
