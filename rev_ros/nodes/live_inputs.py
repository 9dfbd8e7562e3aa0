"""LiveInputs: what policy_node measures, and why it holds the arm.

The newest joint state behind the same plausibility gate as ik_node (a forged or impossible
state never becomes the pose an episode restarts from or a hold target), the tcp it puts the arm
at, ik_node's status word, the camera (rev_ros.nodes.color_input) and the depth stream
(depth_input), and from them the hold reasons. Messages come in through plain methods (the node
owns the subscriptions), so a test feeds it hand-built messages without DDS.
"""
import time

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from rev_msgs_py.errors import MessageError
from rev_msgs_py.joint_state import joint_positions
from rev_msgs_py.time import stamp_to_seconds
from rev_ros.arm import robot
from rev_ros.rollout.observation import LiveObservation

# measured joints faster than this multiple of the command speed limits (config/motion_limits.yaml)
# between two stamped joint states teleported; slower is motion this node missed while busy
TELEPORT_SPEED_RATIO = 1.25
IK_RESYNCING = 'resyncing'  # ik_node's status while its command ramps to the measured joints
IK_STATUS_FRESH_S = 1.5  # a 'resyncing' status older than this no longer holds (ik_node repeats it)
# After the arm jumped (a /sim/reset, a restarted driver) no targets go out for up to this long, or
# until ik_node reports 'resyncing': ik_node ramps its command to the measured joints only while it
# holds (a jump under a live target stream may be forged), and sim_bridge_node holds a reset arm
# until the command comes back near it, so streaming on at once left both waiting for the other.
JUMP_HOLD_S = 1.0
# Holds through which the policy plans on, streaming nothing: ik_node ramps its command to the
# measured joints, which stay put, so the episode restarts from them when the hold begins and a
# point that comes meanwhile is planned (and shown) at once, not after the hold.
PLANNING_HOLDS = ('holding_arm_jumped', 'holding_arm_resyncing')
TRACE_PERIOD_S = 0.1  # the tcp path shown in the markers: one point per this many s of an episode


class LiveInputs:
    """Joint states, ik_node's status, camera and depth of policy_node, and its hold reasons.

    Args:
        cfg: callable returning the node's PolicyNodeConfig (read at each use: live parameters).
        color: the camera stream (`rgb`, `last_time` in monotonic s), a ColorInput.
        depth: the depth stream (`depth`, `camera`, `hold_reason()`), a DepthInput, or None.
        fk: joints (6,) rad -> tcp pose7 (x y z qx qy qz qw), m.
        gate: a JointStateGate (`check(q, t)` -> a verdict with accepted, reason, jumped).
        max_joint_speed: (6,) command speed limits, rad/s.
        warn: warn(text, key) puts a warning on the node's status.
        ik_publishers: callable returning how many publishers ik_status_topic has.
        active: callable, True while an episode runs (jumps, the trace and on_tcp only then).
        on_jump: called with the reason when the measured arm jumped during an episode.
        on_tcp: called with (tcp xyz (3,), time) of each accepted state during an episode.
        clock: monotonic time, s.
    """

    def __init__(self, cfg, color, depth, fk, gate, max_joint_speed, warn, ik_publishers, active, on_jump, on_tcp,
                 clock=time.monotonic):
        self.cfg, self.color, self.depth, self.fk, self.gate = cfg, color, depth, fk, gate
        self.max_joint_speed = np.asarray(max_joint_speed, dtype=float)
        self.warn, self.ik_publishers, self.active = warn, ik_publishers, active
        self.on_jump, self.on_tcp, self.clock = on_jump, on_tcp, clock
        self.tcp_pose = None
        self.q6 = None
        self.gripper_m = robot.GRIPPER_MAX_M
        self.last_joint_time = None
        self.last_joint_stamp = None  # header stamp of the last accepted joint state, s
        self._jump_stamp = None       # header stamp of the first state of a jump the gate is confirming
        self.jump_time = None         # when the measured arm last jumped (monotonic s), see JUMP_HOLD_S
        self.ik_state, self.ik_state_time = '', None  # ik_node's last status word and its receive time
        self.ik_seen = False
        self.tcp_trace = []
        self.last_trace_time = 0.0

    def on_ik_status(self, msg) -> None:
        """Keep ik_node's servo status word ('resyncing' holds the episode, see hold_reason)."""
        word = next((kv.value for kv in msg.values if kv.key == 'status'), '')
        self.ik_state, self.ik_state_time = str(word)[:64], self.clock()

    def watch_ik(self) -> None:
        """Note once that ik_node is there: from then on its absence holds the arm."""
        if not self.ik_seen and self.ik_publishers() > 0:
            self.ik_seen = True

    def teleported(self, q, stamp_s: float) -> bool:
        """True when the move from the last accepted joints to q (6,) rad is a teleport (a reset,
        a restarted driver), not motion this node missed while it was busy (its executor starved
        on a loaded machine): by the states' own stamps, some joint moved faster than
        TELEPORT_SPEED_RATIO times its command speed limit, or the stamps give no usable time
        (unstamped, or the clock went back, as a restarted simulator's does)."""
        dt = None if self.last_joint_stamp is None or self.q6 is None else stamp_s - self.last_joint_stamp
        if dt is None or dt <= 0.0:
            return True
        return float(np.max(np.abs(q - self.q6) / self.max_joint_speed)) / dt > TELEPORT_SPEED_RATIO

    def on_joint_bytes(self, raw: bytes) -> None:
        """/joint_states as CDR bytes: deserialised and read (a malformed one is rejected)."""
        try:
            msg = deserialize_message(raw, JointState)
        except Exception as err:  # noqa: BLE001 - a malformed serialisation is bad input, not a crash
            self.warn(f'joint state rejected: not a sensor_msgs/JointState ({err})', key='joint_state')
            return
        self.on_joint_state(msg)

    def on_joint_state(self, msg: JointState) -> None:
        try:
            q = joint_positions(msg, robot.ARM_JOINTS)
            gripper = joint_positions(msg, [robot.GRIPPER_JOINT])[0] if robot.GRIPPER_JOINT in msg.name else None
        except MessageError as err:
            self.warn(f'joint state rejected: {err}', key='joint_state')
            return
        verdict = self.gate.check(np.asarray(q, dtype=float), self.clock())
        stamp = stamp_to_seconds(msg.header.stamp)
        if not verdict.accepted:  # NaN, beyond the limits, or faster than the joints can move
            if 'faster than the joints can move' in verdict.reason and self._jump_stamp is None:
                self._jump_stamp = stamp  # the arm was there already: the teleport is timed from here
            if not verdict.reason.startswith('waiting for consistent'):  # start-up confirmation: quiet
                self.warn(f'joint state rejected: {verdict.reason}', key='joint_state')
            return
        # a confirmed jump is timed by its first state, not by the confirming one: the gate's
        # confirmation (and a slow reset on a loaded machine) made a teleport look like fast motion
        jumped_at, self._jump_stamp = (self._jump_stamp if verdict.jumped else None), None
        tcp = self.fk(q)
        active = self.active()
        if self.tcp_pose is not None and active:
            jump = float(np.linalg.norm(tcp[:3] - self.tcp_pose[:3]))
            if jump > self.cfg().arm_jump_m and self.teleported(np.asarray(q, dtype=float),
                                                                stamp if jumped_at is None else jumped_at):
                self.on_jump(f'the arm jumped {jump * 100:.1f} cm (reset or restart)')
                self.jump_time = self.clock()
        self.tcp_pose, self.q6, self.last_joint_time = tcp, np.asarray(q, dtype=float), self.clock()
        self.last_joint_stamp = stamp
        if active:  # a referring anchor waits for it
            self.on_tcp(tcp[:3].copy(), self.last_joint_time)
        if gripper is not None and np.isfinite(gripper):
            self.gripper_m = float(gripper)
        now = self.clock()
        if active and now - self.last_trace_time > TRACE_PERIOD_S:
            self.tcp_trace.append(self.tcp_pose[:3].copy())
            self.last_trace_time = now

    def ready(self) -> bool:
        """A camera frame, a measured tcp and (for a point-cloud checkpoint) a depth image are in."""
        depth_ok = self.depth is None or self.depth.depth is not None
        return self.color.rgb is not None and self.tcp_pose is not None and depth_ok

    def frames_stale(self) -> bool:
        """No fresh camera frame (or depth image) to plan from."""
        seen = self.color.last_time
        return (seen is None or self.clock() - seen > self.cfg().camera_timeout_s
                or (self.depth is not None and bool(self.depth.hold_reason()[0])))

    def hold_reason(self) -> tuple:
        """(state, text) of why the arm must be held now, or ('', '')."""
        cfg, now = self.cfg(), self.clock()
        if self.last_joint_time is None or now - self.last_joint_time > cfg.joint_state_timeout_s:
            return 'holding_stale_joint_states', f'no joint states for {cfg.joint_state_timeout_s} s: holding'
        if self.ik_seen and self.ik_publishers() == 0:
            return 'holding_arm_side_gone', 'ik_node is gone (no rev/ik_status publisher): holding'
        if self.ik_state == IK_RESYNCING and now - self.ik_state_time <= IK_STATUS_FRESH_S:
            return 'holding_arm_resyncing', ('ik_node is ramping its command to the measured joints (a reset or '
                                             'a restart): holding until it is done')
        if self.jump_time is not None and now - self.jump_time < JUMP_HOLD_S:
            if self.ik_state != IK_RESYNCING or self.ik_state_time < self.jump_time:
                return 'holding_arm_jumped', ('the arm jumped (a reset or a restart): no targets until ik_node '
                                              'ramps its command to the measured joints')
            self.jump_time = None  # ik_node is resyncing: holding_arm_resyncing takes over
        seen = self.color.last_time
        if seen is None or now - seen > cfg.camera_timeout_s:
            return 'holding_stale_camera', f'no camera image for {cfg.camera_timeout_s} s: holding the arm'
        if self.depth is not None:
            return self.depth.hold_reason()
        return '', ''

    def observation(self, start_s: float, target=None) -> LiveObservation:
        """The measured observation (with `target`, a queued Target: its pose and opening instead),
        for a chunk that starts streaming at `start_s` (monotonic s)."""
        d = self.depth
        depth, camera = (d.depth, d.camera) if d is not None else (None, None)
        if target is None:
            return LiveObservation(self.color.rgb, self.tcp_pose.copy(), self.gripper_m, self.q6, depth, camera,
                                   start_s)
        return LiveObservation(self.color.rgb, target.pose.copy(), target.opening_m, self.q6, depth, camera, start_s)
