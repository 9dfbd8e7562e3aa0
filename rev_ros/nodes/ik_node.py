"""ik_node: tcp pose targets -> IK -> jerk-limited joint commands for the PiPER driver interface.

Subscribes `/rev/target_pose` (PoseStamped, tcp in base_link), `/rev/gripper_cmd` (Float64, m)
and `/joint_states`; publishes `joint_ctrl_single` (JointState joint1..joint6 + gripper) at
`rate_hz` once the first joint state arrived, and `/rev/ik_status` (DiagnosticStatus) on change
and at `status_rate_hz`. All the logic lives in rev_ros.arm.servo.ArmServo; this is the ROS adapter.
"""
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from rev_msgs_py import qos, topics
from rev_msgs_py.errors import MessageError
from rev_msgs_py.joint_state import build_joint_state, joint_positions
from rev_msgs_py.status import make_status
from rev_ros.arm import robot
from rev_ros.arm.motion import MOTION_LIMITS_FILE
from rev_ros.nodes.params import declare_from_dataclass, run_node
from rev_ros.arm.servo import (REJECTED, STATUS_HOLDING, STATUS_OK, ArmServo, ServoConfig,
                           clamp_gripper)

NODE_NAME = 'ik_node'
COMMAND_NAMES = list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT]
LEVEL_OF_STATUS = {STATUS_OK: 'ok', STATUS_HOLDING: 'ok'}  # rejections 'error', the rest 'warn'
WARN_THROTTLE_S = 1.0


@dataclass
class IkNodeConfig:
    """ik_node parameters (mirrored by config/nodes/ik_node.yaml).

    Args:
        target_topic: tcp pose targets (geometry_msgs/PoseStamped).
        gripper_topic: gripper opening commands (std_msgs/Float64, m).
        joint_states_topic: measured joints (sensor_msgs/JointState).
        command_topic: joint commands for the driver (sensor_msgs/JointState, 7 positions).
        status_topic: servo status (diagnostic_msgs/DiagnosticStatus).
        rate_hz: command rate (timer), Hz.
        status_rate_hz: most status messages per second while the status does not change.
        base_frame: the frame targets must be given in.
        target_timeout_s: no target for this long -> brake and hold.
        limits_file: motion limits YAML (bare names are looked up under config/).
        workspace_min: lower corner of the accepted target box in base_link, m.
        workspace_max: upper corner, m.
        reach_radius_m: targets farther from the shoulder are reported unreachable.
        resync_threshold_rad: while holding, a measured joint farther than this from the command
            (e.g. after a simulator reset) restarts the servo from the measured joints.
        precise_timing: run the command cycle on its own thread against absolute deadlines
            (sleep, then a short spin for the last `spin_margin_s`) instead of an rclpy timer,
            whose period jitter in Python is several ms.
        spin_margin_s: busy-wait margin before each deadline, s.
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
    spin_margin_s: float = 0.0005

    def servo_config(self) -> ServoConfig:
        """The ServoConfig these parameters describe."""
        return ServoConfig(rate_hz=self.rate_hz, target_timeout_s=self.target_timeout_s,
                           frame=self.base_frame, workspace_min=tuple(self.workspace_min),
                           workspace_max=tuple(self.workspace_max),
                           reach_radius_m=self.reach_radius_m, limits_file=self.limits_file)


class IkNode(Node):
    """ROS adapter around ArmServo (see module docstring)."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self.cfg = declare_from_dataclass(self, IkNodeConfig())
        self.servo = ArmServo(self.cfg.servo_config())
        self.gripper_m = None  # set from the first joint state, then by gripper commands
        self.started = False
        self.q_measured = None
        self._last_status = None
        self._last_status_time = -np.inf
        self.counts = {'accepted': 0, 'rejected': 0}
        self.cmd_pub = self.create_publisher(JointState, self.cfg.command_topic, qos.COMMANDS)
        self.status_pub = self.create_publisher(DiagnosticStatus, self.cfg.status_topic, qos.LATCHED)
        self.create_subscription(PoseStamped, self.cfg.target_topic, self.on_target, qos.COMMANDS)
        self.create_subscription(Float64, self.cfg.gripper_topic, self.on_gripper, qos.COMMANDS)
        self.create_subscription(JointState, self.cfg.joint_states_topic, self.on_joint_state,
                                 qos.STATE)
        self.lock = threading.Lock()
        if self.cfg.precise_timing:
            self.loop = CommandLoop(self._locked_cycle, 1.0 / self.cfg.rate_hz, self.cfg.spin_margin_s)
        else:
            self.timer = self.create_timer(1.0 / self.cfg.rate_hz, self._locked_cycle)
        self.get_logger().info(
            f'servoing {self.cfg.target_topic} -> {self.cfg.command_topic} at {self.cfg.rate_hz} Hz; '
            f'waiting for {self.cfg.joint_states_topic}')

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _warn(self, text: str) -> None:
        self.get_logger().warning(text, throttle_duration_sec=WARN_THROTTLE_S)

    def _locked_cycle(self) -> None:
        with self.lock:
            self.on_timer()

    def destroy_node(self):
        """Stop the command thread, then destroy the node."""
        if getattr(self, 'loop', None) is not None:
            self.loop.stop()
        return super().destroy_node()

    def on_joint_state(self, msg: JointState) -> None:
        """Keep the measured joints; the first message starts the servo there."""
        with self.lock:
            self._on_joint_state(msg)

    def _on_joint_state(self, msg: JointState) -> None:
        try:
            q = joint_positions(msg, robot.ARM_JOINTS)
        except MessageError as err:
            self._warn(f'ignoring joint state: {err}')
            return
        self.q_measured = q
        if self.gripper_m is None:
            self.gripper_m = _measured_gripper(msg)
        if not self.started:
            self.servo.reset(q)
            self.started = True
            self.get_logger().info(f'first joint state: starting at q={np.round(q, 3).tolist()}')
        elif self._holding_far_from(q):
            self.get_logger().warning('measured joints moved away while holding: resyncing servo')
            self.servo.reset(q)

    def _holding_far_from(self, q) -> bool:
        gen = self.servo.generator
        return (gen.stopping and gen.at_rest
                and float(np.max(np.abs(q - gen.q))) > self.cfg.resync_threshold_rad)

    def on_target(self, msg: PoseStamped) -> None:
        """Hand a tcp target to the servo (it validates); warn on rejection."""
        with self.lock:
            self._on_target(msg)

    def _on_target(self, msg: PoseStamped) -> None:
        p, o = msg.pose.position, msg.pose.orientation
        verdict = self.servo.set_target((p.x, p.y, p.z), (o.x, o.y, o.z, o.w), self._now(),
                                        msg.header.frame_id)
        self.counts['accepted' if verdict.accepted else 'rejected'] += 1
        if not verdict.accepted:
            self._warn(f'target rejected ({verdict.status}): {verdict.message}')

    def on_gripper(self, msg: Float64) -> None:
        """Store the gripper opening, clipped to 0 .. 0.08 m; NaN/inf are rejected."""
        try:
            self.gripper_m = clamp_gripper(msg.data)
        except ValueError as err:
            self._warn(f'gripper command rejected (invalid_input): {err}')

    def on_timer(self) -> None:
        """One servo cycle: publish the joint command and, when due, the status."""
        if not self.started:
            return
        now = self._now()
        cmd = self.servo.update(now)
        gripper = 0.0 if self.gripper_m is None else self.gripper_m
        positions = np.append(cmd.q, gripper)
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
                  'targets_rejected': self.counts['rejected'],
                  'max_joint_speed_rad_s': float(np.max(np.abs(cmd.qd)))}
        if ik is not None:
            values.update(position_error_m=ik.position_error_m,
                          rotation_error_rad=ik.rotation_error_rad, iterations=ik.iterations)
        message = f'{cmd.status}: {cmd.status_message}' if cmd.status_message else cmd.status
        self.status_pub.publish(make_status(NODE_NAME, level, message, values))


class CommandLoop:
    """Calls `cycle()` every `period_s` against absolute deadlines on a daemon thread.

    Sleeping until `margin_s` before each deadline and spinning the rest keeps the period
    deviation well under a millisecond on an idle core; a cycle that overruns is followed by
    the next deadline on the original grid (no catch-up burst).
    """

    def __init__(self, cycle, period_s: float, margin_s: float):
        self.cycle, self.period, self.margin = cycle, period_s, margin_s
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True, name='ik_command_loop')
        self.thread.start()

    def _run(self) -> None:
        deadline = time.perf_counter() + self.period
        while self.running:
            remaining = deadline - time.perf_counter()
            if remaining > self.margin:
                time.sleep(remaining - self.margin)
            while time.perf_counter() < deadline:
                pass
            if not self.running:
                return
            self.cycle()
            deadline += self.period
            now = time.perf_counter()
            if now > deadline:  # overrun: skip to the next slot on the grid
                deadline += self.period * np.ceil((now - deadline) / self.period)

    def stop(self) -> None:
        """Stop after the current cycle."""
        self.running = False
        self.thread.join(timeout=1.0)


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
