"""ik_node: tcp pose targets -> IK -> jerk-limited joint commands for the PiPER driver interface.

Subscribes `/rev/target_pose` (PoseStamped, tcp in base_link), `/rev/gripper_cmd` (Float64, m)
and `/joint_states`; publishes `joint_ctrl_single` (JointState joint1..joint6 + gripper) at
`rate_hz` once the first joint state arrived, and `/rev/ik_status` (DiagnosticStatus) on change
and at `status_rate_hz`. All the logic lives in rev_ros.arm.servo.ArmServo; this is the ROS adapter.
"""
import sys
import threading
import time
from dataclasses import dataclass, fields

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty, Float64

from rev_msgs_py import qos, topics
from rev_msgs_py.errors import MessageError
from rev_msgs_py.joint_state import build_joint_state, joint_positions
from rev_msgs_py.status import make_status
from rev_ros.arm import robot
from rev_ros.arm.gripper import GripperRamp
from rev_ros.arm.motion import MOTION_LIMITS_FILE
from rev_msgs_py.params import declare_from_dataclass, watch_parameters
from rev_ros.nodes.runner import run_node
from rev_ros.rollout.periodic import check_priority, refused_scheduling, set_fifo_scheduling
from rev_ros.arm.servo import (REJECTED, STATUS_HOLDING, STATUS_OK, STATUS_STALE_STOPPING, ArmServo,
                           ServoConfig, clamp_gripper)
from rev_runtime.polled import PolledSubscription

NODE_NAME = 'ik_node'
COMMAND_NAMES = list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT]
LEVEL_OF_STATUS = {STATUS_OK: 'ok', STATUS_HOLDING: 'ok'}  # rejections 'error', the rest 'warn'
WARN_THROTTLE_S = 1.0
# Live on `ros2 param set`: the servo's LIVE_FIELDS; everything else needs a restart.
LIVE = ('target_timeout_s', 'workspace_min', 'workspace_max', 'reach_radius_m', 'resync_threshold_rad',
        'tracking_warn_m')
RANGES = {'rate_hz': (10.0, 1000.0), 'status_rate_hz': (0.1, 100.0), 'target_timeout_s': (0.01, 10.0),
          'reach_radius_m': (0.05, 2.0), 'resync_threshold_rad': (0.001, 3.2), 'spin_margin_s': (0.0, 0.01),
          'command_priority': (0, 99), 'tracking_warn_m': (0.001, 1.0), 'target_liveliness_s': (0.0, 10.0)}


@dataclass
class IkNodeConfig:
    """ik_node parameters (config/nodes/ik_node.yaml is generated from them by `rev config dump`).

    Args:
        target_topic: tcp pose target input (geometry_msgs/PoseStamped in base_frame).
        gripper_topic: gripper opening command input (std_msgs/Float64, m, clamped to 0 to 0.08).
        joint_states_topic: measured joints input (sensor_msgs/JointState, joint1..joint6 + gripper).
        command_topic: joint command output for the driver (sensor_msgs/JointState, joint1..joint6 rad
            + gripper m).
        status_topic: servo status output (diagnostic_msgs/DiagnosticStatus, latched).
        rate_hz: joint command rate, Hz (10 to 1000).
        status_rate_hz: most status messages per second while the status does not change, Hz (0.1 to 100).
        base_frame: the only frame targets are accepted in.
        target_timeout_s: no target for this long brakes the arm within the limits and holds it,
            s (0.01 to 10).
        limits_file: motion limits YAML (velocity, acceleration, jerk); a bare name is looked up
            under config/.
        workspace_min: lower corner x y z of the accepted target box, m in base_frame.
        workspace_max: upper corner x y z of that box, m, above workspace_min on every axis.
        reach_radius_m: targets farther than this from the shoulder are reported unreachable,
            m (0.05 to 2).
        resync_threshold_rad: a measured joint this far from a holding command (or an arm standing
            still this far from a moving one for 1 s) makes the command ramp to the measured joints,
            rad (0.001 to 3.2).
        precise_timing: run the command cycle on its own thread against absolute deadlines instead of
            an rclpy timer, whose period jitter in Python is several ms.
        spin_margin_s: busy-wait before each deadline, s (0 to 0.01); 0 only sleeps, which costs no CPU.
        command_priority: SCHED_FIFO priority of the command thread with precise_timing, 0 to 99 (0 = the
            normal scheduler), as ros2_control's controller manager runs its loop. Refused without root
            or an rtprio limit: a warning. Read at start-up.
        tracking_warn_m: the status warns while the measured tcp is farther than this from the last
            accepted target, m (0.001 to 1).
        liveliness_topic: std_msgs/Empty topic whose publishers' DDS liveliness is watched; a target
            streamer (policy_node) publishes nothing on it but offers a liveliness lease.
        target_liveliness_s: the lease the watch requests, s (0 to 10): when every publisher of
            liveliness_topic is gone this long the servo brakes at once, not after target_timeout_s.
            0 = no watch.
    """

    target_topic: str = topics.TARGET_POSE
    gripper_topic: str = topics.GRIPPER_CMD
    joint_states_topic: str = topics.JOINT_STATES
    command_topic: str = topics.JOINT_CTRL_SINGLE
    status_topic: str = topics.IK_STATUS
    rate_hz: float = 200.0
    status_rate_hz: float = 10.0
    base_frame: str = topics.BASE_FRAME
    target_timeout_s: float = 0.2
    limits_file: str = MOTION_LIMITS_FILE
    workspace_min: tuple = ServoConfig.workspace_min
    workspace_max: tuple = ServoConfig.workspace_max
    reach_radius_m: float = ServoConfig.reach_radius_m
    resync_threshold_rad: float = 0.1
    precise_timing: bool = True
    spin_margin_s: float = 0.0
    command_priority: int = 50
    tracking_warn_m: float = 0.05
    liveliness_topic: str = topics.TARGET_STREAM_ALIVE
    target_liveliness_s: float = 0.15

    def servo_config(self) -> ServoConfig:
        """The ServoConfig these parameters describe."""
        return ServoConfig(rate_hz=self.rate_hz, target_timeout_s=self.target_timeout_s,
                           frame=self.base_frame, workspace_min=tuple(self.workspace_min),
                           workspace_max=tuple(self.workspace_max),
                           reach_radius_m=self.reach_radius_m, limits_file=self.limits_file,
                           resync_threshold_rad=self.resync_threshold_rad)


READ_ONLY = tuple(f.name for f in fields(IkNodeConfig) if f.name not in LIVE)


class IkNode(Node):
    """ROS adapter around ArmServo (see module docstring)."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.cfg = declare_from_dataclass(self, IkNodeConfig(), read_only=READ_ONLY, ranges=RANGES)
        self.servo = ArmServo(self.cfg.servo_config())
        watch_parameters(self, lambda: self.cfg, self._apply_config, _check_config)
        self.gripper = GripperRamp(1.0 / self.cfg.rate_hz)  # starts at the first measured opening
        self._source_was_lost = False
        self._last_target_rx = None  # node clock s when the last target arrived
        self._braked_stale = False   # a stale stop since then (said when targets come again)
        self._last_joint_rx = None   # node clock s when the last joint state arrived
        self._joint_gap_max = 0.0    # longest wait between two joint states since the last target, s
        self.streamer_gone = False  # liveliness lost and not back: targets are its remains, ignored
        self.q_measured = None
        self.target_position = None  # (3,) last accepted target, m
        self._last_warn = {}
        self._last_status = None
        self._last_status_time = -np.inf
        self.counts = {'accepted': 0, 'rejected': 0, 'ignored': 0}
        self.cmd_pub = self.create_publisher(JointState, self.cfg.command_topic, qos.COMMANDS)
        self.status_pub = self.create_publisher(DiagnosticStatus, self.cfg.status_topic, qos.LATCHED)
        self.create_subscription(PoseStamped, self.cfg.target_topic, self.on_target, qos.COMMANDS)
        self.create_subscription(Float64, self.cfg.gripper_topic, self.on_gripper, qos.COMMANDS)
        # taken at the start of every command cycle, not by the executor (rev_runtime.polled)
        self.joint_states = PolledSubscription(
            self, JointState, self.cfg.joint_states_topic, qos.STATE,
            on_error=lambda err: self._warn(f'could not take a joint state: {type(err).__name__}: {err}', key='take'))
        self.lock = threading.Lock()
        self._watch_target_liveliness()
        if self.cfg.precise_timing:
            self.loop = CommandLoop(self._locked_cycle, 1.0 / self.cfg.rate_hz, self.cfg.spin_margin_s,
                                    alive=self.context.ok, priority=self.cfg.command_priority)
            scheduling = self.loop.scheduling
            refused = refused_scheduling(self.cfg.command_priority, scheduling)
            if refused:
                self.get_logger().warning(f'command loop thread: {refused}')
        else:
            self.timer = self.create_timer(1.0 / self.cfg.rate_hz, self._locked_cycle)
            scheduling = 'rclpy timer'
        self.get_logger().info(
            f'servoing {self.cfg.target_topic} -> {self.cfg.command_topic} at {self.cfg.rate_hz} Hz '
            f'({scheduling}); waiting for {self.cfg.joint_states_topic}')

    def _apply_config(self, cfg) -> None:
        """A validated live change: the servo takes it at the next cycle."""
        with self.lock:
            self.servo.reconfigure(cfg.servo_config())
            self.cfg = cfg

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    @property
    def started(self) -> bool:
        """True once consistent joint states started the servo (commands flow from then on)."""
        return self.servo.started

    def _warn(self, text: str, key: str = '') -> None:
        """Warning throttled per kind (key, default the first word) to one per WARN_THROTTLE_S."""
        key = key or text.split(' ', 1)[0]
        now = time.monotonic()
        if now - self._last_warn.get(key, -np.inf) >= WARN_THROTTLE_S:
            self._last_warn[key] = now
            self.get_logger().warning(text)

    def _locked_cycle(self) -> None:
        with self.lock:
            for msg in self.joint_states.take_all():  # the measured joints received since the last cycle
                self._on_joint_state(msg)
            self.on_timer()

    def destroy_node(self):
        """Stop the command thread, then destroy the node."""
        if getattr(self, 'loop', None) is not None:
            self.loop.stop()
        return super().destroy_node()

    def _on_joint_state(self, msg: JointState) -> None:
        """Keep the measured joints; the first message starts the servo there (the command
        cycle calls it, under the lock, for each joint state taken)."""
        now = self._now()
        if self._last_joint_rx is not None:
            self._joint_gap_max = max(self._joint_gap_max, now - self._last_joint_rx)
        self._last_joint_rx = now
        try:
            if robot.DRIVER_JOINT_NAMES[0] in msg.name:
                raise MessageError(f'driver-style names {list(msg.name)} (joint0..joint6 are shifted '
                                   f'by one): expected {list(robot.ARM_JOINTS)}')
            q = joint_positions(msg, robot.ARM_JOINTS)
        except MessageError as err:
            self._warn(f'ignoring joint state: {err}')
            return
        was_started, was_resyncing = self.started, self.servo.resyncing
        verdict = self.servo.observe_joints(q, now)
        if not verdict.accepted:
            self._warn(f'ignoring joint state: {verdict.reason}')
            return
        self.q_measured = q
        if not was_started:
            self.gripper.reset(_measured_gripper(msg))
            self.get_logger().info(f'first joint states: starting at q={np.round(q, 3).tolist()}')
        elif verdict.jumped:
            # an ordinary /sim/reset or a restarted driver: expected, so INFO (the status says it too)
            self.get_logger().info(f'measured {verdict.reason}; the command ramps, it does not jump')
        elif self.servo.resyncing and not was_resyncing:  # e.g. an arm that stands still away from its command
            self.get_logger().info(self.servo.resync_message)

    def _watch_target_liveliness(self) -> None:
        """Watch the DDS liveliness of liveliness_topic's publishers (see target_liveliness_s).
        A publisher offering a longer lease, or none, is not matched by it, and that is not
        reported."""
        if self.cfg.target_liveliness_s <= 0:
            return
        events = SubscriptionEventCallbacks(liveliness=self._on_target_liveliness,
                                            incompatible_qos=lambda _event: None)
        self.create_subscription(Empty, self.cfg.liveliness_topic, lambda _msg: None,
                                 qos.with_liveliness(qos.COMMANDS, self.cfg.target_liveliness_s),
                                 event_callbacks=events)

    def _on_target_liveliness(self, event) -> None:
        """Every target streamer watched on liveliness_topic is gone: brake now, and ignore
        targets and gripper commands until one is alive again. What still arrives then comes
        from the remains of the node that went (the stream process of a policy_node killed
        with -9 publishes for up to about 0.1 s more, until the kernel has torn the node down):
        following it would drive the arm on without the node that planned it."""
        if event.alive_count > 0:
            if self.streamer_gone:
                self.streamer_gone = False
                self.get_logger().info('a target streamer is alive again: accepting its targets')
            return
        if event.alive_count_change >= 0:
            return
        with self.lock:
            self.streamer_gone = True
            self.servo.source_lost('target streamer gone (DDS liveliness lost)')
        self._warn('target streamer gone (its DDS liveliness lease on '
                   f'{self.cfg.liveliness_topic} ran out): braking; its targets are ignored until one is alive again')

    def on_target(self, msg: PoseStamped) -> None:
        """Hand a tcp target to the servo (it validates); warn on rejection."""
        with self.lock:
            self._on_target(msg)

    def _on_target(self, msg: PoseStamped) -> None:
        if self.streamer_gone:
            self.counts['ignored'] += 1
            return
        now = self._now()
        self._say_targets_again(msg, now)
        p, o = msg.pose.position, msg.pose.orientation
        verdict = self.servo.set_target((p.x, p.y, p.z), (o.x, o.y, o.z, o.w), now,
                                        msg.header.frame_id)
        self.counts['accepted' if verdict.accepted else 'rejected'] += 1
        if verdict.accepted:
            self.target_position = np.array([p.x, p.y, p.z])
        if not verdict.accepted:
            self._warn(f'target rejected ({verdict.status}): {verdict.message}')

    def _say_targets_again(self, msg: PoseStamped, now: float) -> None:
        """After a stale stop, say how long targets were missing, how old the first one back was
        when it arrived (old: they waited on this side; fresh: the stream itself paused) and the
        longest wait between joint states meanwhile (they are taken by the command cycle, the
        targets by the executor; long: the arm side or the command cycle stalled; short: the
        targets were held up, in this node's executor or on the topic, e.g. a lost sample
        repaired by the reliable QoS)."""
        last, self._last_target_rx = self._last_target_rx, now
        joint_gap, self._joint_gap_max = self._joint_gap_max, 0.0
        if not self._braked_stale or last is None:
            return
        self._braked_stale = False
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        age = f'{1000 * (now - stamp):.0f} ms' if stamp > 0 else 'unknown (no stamp)'
        self.get_logger().info(f'targets again after a stale stop: none arrived for {now - last:.2f} s; '
                               f'the first one back was stamped {age} before it arrived; joint states '
                               f'meanwhile at most {1000 * joint_gap:.0f} ms apart (as long as the target gap: '
                               f'the arm side or the command cycle stalled; short: the targets were held up, '
                               f'in this node\'s executor or on the topic)')

    def on_gripper(self, msg: Float64) -> None:
        """Store the gripper opening, clipped to 0 .. 0.08 m; NaN/inf are rejected."""
        try:
            opening = clamp_gripper(msg.data)
        except (TypeError, ValueError) as err:
            self._warn(f'gripper command rejected (invalid_input): {err}', 'gripper_rejected')
            return
        if opening != msg.data:
            self._warn(f'gripper command {msg.data:.4g} m clamped to {opening:.4g} m '
                       f'({robot.GRIPPER_MIN_M} .. {robot.GRIPPER_MAX_M} m)', 'gripper_clamped')
        with self.lock:
            if not self.streamer_gone:
                self.gripper.set_goal(opening)

    def on_timer(self) -> None:
        """One servo cycle: publish the joint command and, when due, the status."""
        if not self.started:
            return
        now = self._now()
        cmd = self.servo.update(now)
        if cmd.status == STATUS_STALE_STOPPING:
            self._braked_stale = True
        if cmd.source_lost != self._source_was_lost:  # a streamer gone stops the fingers with the arm,
            self.gripper.hold(cmd.source_lost)  # until targets resume or a new gripper command arrives
            self._source_was_lost = cmd.source_lost
        positions = np.append(cmd.q, self.gripper.update())
        self.cmd_pub.publish(build_joint_state(COMMAND_NAMES, positions,
                                               stamp=self.get_clock().now().to_msg()))
        self._publish_status(cmd, now)

    def _publish_status(self, cmd, now: float) -> None:
        changed = cmd.status != self._last_status
        if not changed and now - self._last_status_time < 1.0 / self.cfg.status_rate_hz:
            return
        self._last_status, self._last_status_time = cmd.status, now
        level = 'error' if cmd.status in REJECTED else LEVEL_OF_STATUS.get(cmd.status, 'warn')
        ik = self.servo.last_ik
        values = {'status': cmd.status, 'targets_accepted': self.counts['accepted'],
                  'targets_rejected': self.counts['rejected'], 'targets_ignored': self.counts['ignored'],
                  'max_joint_speed_rad_s': float(np.max(np.abs(cmd.qd)))}
        if ik is not None:
            values.update(position_error_m=ik.position_error_m,
                          rotation_error_rad=ik.rotation_error_rad, iterations=ik.iterations)
        message = f'{cmd.status}: {cmd.status_message}' if cmd.status_message else cmd.status
        error = self.tracking_error()
        if error is not None:
            values['tracking_error_m'] = error
            if error > self.cfg.tracking_warn_m and cmd.status not in (STATUS_HOLDING,):
                level = 'error' if level == 'error' else 'warn'
                message += (f'; tracking error {100 * error:.1f} cm above {100 * self.cfg.tracking_warn_m:.1f} cm: '
                            f'the arm is not following the commanded path')
        self.status_pub.publish(make_status(NODE_NAME, level, message, values))

    def tracking_error(self):
        """Distance between the measured tcp and the last accepted target, m (None before both)."""
        if self.q_measured is None or self.target_position is None:
            return None
        return float(np.linalg.norm(self.servo.kin.fk(self.q_measured).position - self.target_position))


def _check_config(cfg) -> str:
    """'' when a live change of ik_node's parameters is consistent, else the reason."""
    lo, hi = np.asarray(cfg.workspace_min, dtype=float), np.asarray(cfg.workspace_max, dtype=float)
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(np.r_[lo, hi])):
        return 'workspace_min and workspace_max need 3 finite values each (m)'
    if np.any(lo >= hi):
        return f'workspace_min {lo.tolist()} must be below workspace_max {hi.tolist()} on every axis'
    try:
        cfg.servo_config()
    except ValueError as err:
        return str(err)
    return ''


class CommandLoop:
    """Calls `cycle()` every `period_s` against absolute deadlines on a daemon thread.

    Sleeping until `margin_s` before each deadline and spinning the rest keeps the period
    deviation well under a millisecond on an idle core; a cycle that overruns is followed by
    the next deadline on the original grid (no catch-up burst). The loop ends quietly when
    `alive()` turns False (the rclpy context was shut down under it); run_node stops it first.
    `priority` > 0 asks for SCHED_FIFO on the thread (see set_fifo_scheduling); `scheduling`
    says what it got.
    """

    def __init__(self, cycle, period_s: float, margin_s: float, alive=lambda: True, priority: int = 0):
        self.cycle, self.period, self.margin, self.alive = cycle, period_s, margin_s, alive
        self.priority = check_priority(priority)
        self.scheduling = 'normal'
        self.running = True
        self._started = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True, name='ik_command_loop')
        self.thread.start()
        self._started.wait(5.0)  # so that `scheduling` is known

    def _run(self) -> None:
        self.scheduling = set_fifo_scheduling(self.priority)
        self._started.set()
        deadline = time.perf_counter() + self.period
        while self.running:
            remaining = deadline - time.perf_counter()
            if remaining > self.margin:
                time.sleep(remaining - self.margin)
            while time.perf_counter() < deadline:
                pass
            if not (self.running and self.alive()):
                return
            try:
                self.cycle()
            except Exception:  # publishing into a context that is going away: end quietly
                if self.running and self.alive():
                    raise
                return
            deadline += self.period
            now = time.perf_counter()
            if now > deadline:  # overrun: skip to the next slot on the grid
                deadline += self.period * np.ceil((now - deadline) / self.period)

    def stop(self) -> None:
        """Stop after the current cycle."""
        self.running = False
        self.thread.join(timeout=5.0)  # a loaded machine may deschedule it: wait it out before destroy


def _measured_gripper(msg: JointState) -> float:
    """Gripper opening (m) of a joint state: 'gripper', else joint7 + joint8, else 0."""
    for names in ([robot.GRIPPER_JOINT], list(robot.FINGER_JOINTS)):
        try:
            return clamp_gripper(float(np.sum(joint_positions(msg, names))))
        except (MessageError, ValueError):
            continue
    return 0.0


def main(args=None):
    """Entry point of the `ik_node` executable."""
    return run_node(NODE_NAME, __doc__, IkNodeConfig(), IkNode, args)


if __name__ == '__main__':
    sys.exit(main())
