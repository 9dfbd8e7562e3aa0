"""policy_node: the ReV closed loop on live topics.

Subscribes the camera (raw or compressed, any size: rev_ros.nodes.color_input), joint_states,
referring_point (one point) and referring_path (several, in order); streams the planned fine
segment as rev/target_pose + rev/gripper_cmd at the control rate; publishes the anchor plan
(rev/anchors), RViz markers (rev/markers: every point with its slot k) and a status
(rev/policy_status).

States: waiting_for_inputs -> ready (until rev/reset or a referring point) -> running -> done;
holding_stale_camera / holding_stale_joint_states / holding_arm_side_gone hold the arm. After
a hold of the arm side, or when the measured tcp jumps (a sim reset, a restart), the episode
restarts from the measured pose instead of resuming an old plan; after a jump no targets go out
(holding_arm_jumped, up to JUMP_HOLD_S) until ik_node ramps its command to the measured joints.
Through that hold and holding_arm_resyncing (PLANNING_HOLDS) planning goes on from the measured
pose, so a point then gets its plan (rev/anchors) at once and the stream starts from a full queue.

Planning runs in a child process (PlannerProcess; `planner:=thread`: a worker thread of this
one), so it never holds Python's interpreter lock against this node's callbacks; everything
touching the policy runs there. The queued targets are published at the control rate by a
StreamPlayer in a second child process (rev_ros.nodes.stream_process; `stream:=thread`: a thread
of this one), told every change of the queue (TargetStream's sink); a feed thread learns what
went out and keeps the queue fed, the executor's timer does the bookkeeping, both under one
lock. The next
segment is planned `lookahead` targets before the current one runs out, or earlier when recent
steps were slower than that (`adaptive_lookahead`). A new point list gives up a running step
for the old one (preempt); rev/anchors goes out as soon as the global head is done. A
moving point is led by its velocity (PolicyController, `lead_moving_points`). Points (one, or the list of a path,
which replaces the whole list) follow RevPolicy.set_referring_points: slots k1 < k2 < ... after
the executed history; a list moved by at most `retarget_m` per point keeps its slots (a moving
point), any other list is new. New points never stop the stream: the re-plan starts from the
pose of a target still ahead and is spliced in after it (TargetStream.splice: continuous in
position and velocity). Bursts are coalesced: the latest list wins, at most one re-plan per
`min_replan_interval_s`. A point while `ready` starts the episode; one after `done` is kept
for the next rev/reset.
"""
import functools
import sys
import threading
import time
from collections import deque

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty, Float64
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from rev_msgs_py import qos, topics, viz
from rev_msgs_py.errors import MessageError
from rev_runtime.executors import ThreadWake
from rev_msgs_py.geometry import point_stamped_to_referring_point, pose7_to_pose_stamped
from rev_msgs_py.joint_state import joint_positions
from rev_runtime.polled import PolledSubscription
from rev_msgs_py.status import make_status
from rev_msgs_py.time import stamp_to_seconds
from rev_ros.arm import robot
from rev_msgs_py.params import declare_from_dataclass, watch_parameters
from rev_ros.nodes.runner import run_node
from rev_ros.nodes.color_input import ColorInput
from rev_ros.nodes.policy_config import (RANGES, PolicyNodeConfig, check_config, check_workspace, default_checkpoint,
                                         gripper_guard_of, known_frames, read_only_names, unknown_frame_hint)
from rev_ros.nodes.status_board import StatusBoard
from rev_ros.rollout.observation import LiveObservation
from rev_ros.rollout.periodic import PeriodicThread, refused_scheduling
from rev_ros.rollout.planner_thread import PlannerThread
from rev_ros.rollout.point_follow import PointTrack, follow_weights
from rev_ros.rollout.reach_hold import ReachHold, reach_index
from rev_ros.rollout.point_passes import PointPasses
from rev_ros.rollout.target_stream import TargetStream

NAME = 'policy_node'
REJECTED_MARKER_ID = 900


READY_HINT = 'call rev/reset or publish a referring point to start'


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
PATH_BYTES_PER_POSE = 256  # a serialised PoseStamped is ~80 bytes plus its frame_id
SWITCH_INTERVAL_S = 0.001  # sys.setswitchinterval of the node process (see main)
LOOKAHEAD_MARGIN = 1.5  # adaptive lookahead: the slowest recent step times this, plus 2 targets
JOINT_STATE_PERIOD_S = 0.02  # /joint_states is read every this many s, its newest message (_on_joint_timer)
# Holds through which the policy plans on, streaming nothing: ik_node ramps its command to the
# measured joints, which stay put, so the episode restarts from them when the hold begins and a
# point that comes meanwhile is planned (and shown) at once, not after the hold.
PLANNING_HOLDS = ('holding_arm_jumped', 'holding_arm_resyncing')
RESUME_MOVED_M = 0.01  # a tcp that moved more than this during such a hold is planned from again


class PolicyNode(Node):
    """Thin adapter: topics <-> PolicyController (rev_core.RevPolicy) through a PlannerProcess
    (or a PlannerThread)."""

    def __init__(self, policy=None):
        super().__init__(NAME)
        defaults = PolicyNodeConfig()
        self.cfg = declare_from_dataclass(self, defaults, read_only=read_only_names(defaults), ranges=RANGES)
        reason = check_config(self.cfg)
        if reason:
            raise ValueError(f'bad parameters: {reason}')
        self.frames = known_frames(self.cfg)
        from rev_ros.arm.kinematics import PiperKinematics
        from rev_ros.arm.joint_gate import JointStateGate
        self.kin = PiperKinematics()
        # the same plausibility gate as ik_node: a forged or impossible state never becomes the
        # pose an episode restarts from or a hold target
        self.joint_gate = JointStateGate(self.kin.lower, self.kin.upper, robot.ARM_MAX_VELOCITY)
        from rev_ros.arm.motion import load_motion_limits
        self.max_joint_speed = np.asarray(load_motion_limits().max_velocity, dtype=float)
        # a finished plan wakes the executor at once (collected in _on_plan_ready, not at the next tick)
        self._plan_ready = ThreadWake(self, self._locked(self._on_plan_ready))
        self._plan_to_show = None
        self._show_plan = ThreadWake(self, self._on_show_plan)
        self.planner = self._make_planner(policy)
        self._planner_epoch = self.planner.epoch
        info = self.planner.info
        if info.warm_up_error:
            self.get_logger().warning(f'warm-up failed ({info.warm_up_error}); the first step traces the networks')
        elif info.warm_up_s:
            self.get_logger().info(f'networks traced in {info.warm_up_s:.2f} s')
        self._init_state()
        self._init_io()
        watch_parameters(self, lambda: self.cfg, self._apply_config, check_config)
        self.timer = self.create_timer(1.0 / self.cfg.control_rate_hz, self._locked(self._on_timer))
        self.player = self._make_player()
        self.stream.sink = self.player.send
        self._send_follow(self.cfg)
        refused = refused_scheduling(self.cfg.stream_priority, self.player.scheduling)
        if refused:
            self.get_logger().warning(f'target stream: {refused}')
        # keeps the queue fed and learns what was streamed (the player publishes the targets; a
        # stream process's reports also run _stream_tick at once, on its reader thread)
        self.feeder = PeriodicThread(1.0 / self.cfg.control_rate_hz, self._stream_tick, name='policy_stream_feed',
                                     on_error=self._on_stream_error)
        where = 'a child process' if self.cfg.stream == 'process' else 'a thread'
        self.get_logger().info(f'checkpoint {self.checkpoint}, streaming at {self.cfg.control_rate_hz} Hz '
                               f'from {where} ({self.player.scheduling}); '
                               + (READY_HINT if not self.cfg.auto_start else 'auto_start'))

    def _make_player(self):
        """What publishes the targets (`stream` parameter): a child process or a thread."""
        from rev_ros.nodes.stream_process import StreamProcess, StreamSpec, StreamThread
        period = 1.0 / self.cfg.control_rate_hz
        if self.cfg.stream == 'thread':
            return StreamThread(period, self._publish_target, self.cfg.stream_priority, self._on_stream_error)
        spec = StreamSpec(f'{self.get_name()}_stream', self.get_namespace(),
                          self.resolve_topic_name(self.cfg.target_pose_topic),
                          self.resolve_topic_name(self.cfg.gripper_topic),
                          self.cfg.base_frame, period, self.cfg.stream_priority,
                          bool(self.get_parameter('use_sim_time').value))
        return StreamProcess(spec, on_restart=self._refill_player, on_report=self._stream_tick)

    def _refill_player(self) -> list:
        """A new stream process (the old one died): the commands that give it the queue."""
        with self.lock:
            self._warn('the target stream process died and was replaced', key='stream')
            return [('append', list(self.stream.queue))]

    def _send_follow(self, cfg) -> None:
        """How the player follows moving points and waits for the arm at a referring anchor."""
        self.player.send(('follow', cfg.follow_moving_points, cfg.point_lead_s, cfg.follow_max_offset_m))
        self.player.send(('reach', cfg.reach_tolerance_m, cfg.reach_max_hold_s))

    def _set_player_open(self, is_open: bool) -> None:
        if is_open != self._player_open:
            self._player_open = is_open
            self.player.send(('open', is_open))

    def _make_planner(self, policy=None):
        """The planner (`planner` parameter): the policy in a child process, or on a thread of
        this one (always for a `policy` object given to the constructor)."""
        from rev_ros.rollout.policy_loading import build_controller
        spec = self._policy_spec(self.cfg)
        if policy is None and self.cfg.planner == 'process':
            from rev_ros.rollout.planner_process import PlannerProcess
            return PlannerProcess(spec, on_result=self._plan_ready.trigger, on_anchors=self._on_early_anchors)
        controller, info = build_controller(spec, policy)
        if info.early_anchors:  # the plan is shown once the GDH is done
            controller.policy.on_anchors = self._on_early_anchors
        return PlannerThread(controller, on_result=self._plan_ready.trigger, info=info)

    def _policy_spec(self, cfg):
        from rev_ros.rollout.policy_loading import PolicySpec
        self.checkpoint = cfg.checkpoint or default_checkpoint()
        return PolicySpec(self.checkpoint, method=cfg.method, device=cfg.device, ddim_steps=cfg.ddim_steps or None,
                          tpp_every=cfg.tpp_every or None, interpolator=cfg.interpolator,
                          gripper_guard=gripper_guard_of(cfg), retarget_m=cfg.retarget_m,
                          controller=self._controller_config(cfg), priority=cfg.planner_priority,
                          priority_scope=cfg.planner_priority_scope, nice=cfg.planner_nice)

    @staticmethod
    def _controller_config(cfg):
        from rev_ros.rollout.policy_controller import ControllerConfig
        return ControllerConfig(control_dt=1.0 / cfg.control_rate_hz, time_scale_referring=cfg.time_scale_referring,
                                referring_max_speed_mps=cfg.referring_max_speed_mps,
                                referring_dwell=cfg.referring_dwell,
                                referring_max_stretch=cfg.referring_max_stretch,
                                lead_moving_points=cfg.lead_moving_points,
                                point_lead_s=cfg.point_lead_s, follow_moving_points=cfg.follow_moving_points,
                                follow_max_offset_m=cfg.follow_max_offset_m,
                                reach=ReachHold(cfg.reach_tolerance_m, cfg.reach_max_hold_s))

    def _apply_config(self, cfg):
        """A live parameter change (validated by check_config) takes effect now."""
        self.cfg = cfg
        self.frames = known_frames(cfg)
        self._send_follow(cfg)
        self.planner.configure_controller(self._controller_config(cfg))
        self.planner.configure(ddim_steps=cfg.ddim_steps or self.default_ddim_steps,
                               tpp_every=cfg.tpp_every or None, interpolator=cfg.interpolator,
                               retarget_m=cfg.retarget_m, gripper_guard=gripper_guard_of(cfg))

    def _init_state(self):
        self.checkpoint = getattr(self, 'checkpoint', '(given)')
        self.default_ddim_steps = self.planner.info.ddim_steps
        self.tcp_pose = None
        self.q6 = None
        self.last_joint_time = None
        self.last_joint_stamp = None  # header stamp of the last accepted joint state, s
        self._jump_stamp = None       # header stamp of the first state of a jump the gate is confirming
        self.ik_state, self.ik_state_time = '', None  # ik_node's last status word and its receive time
        self.gripper_m = robot.GRIPPER_MAX_M
        self.stream = TargetStream()
        self.track = PointTrack()     # where the points were seen, when (monotonic s): moving points
        # the stream thread pops targets while the executor plans, splices and holds: both under
        # this lock; the executor opens the stream (running, nothing holds the arm) or closes it
        self.lock = threading.RLock()
        self.stream_open = False
        self._player_open = False     # what the player was last told
        self._player_hold = False     # the player was given a hold pose
        self._player_expecting = False
        self._dry_seen = 0
        self.status = StatusBoard()
        self.episode_active = False
        self.points = []              # referring points in order (base_frame, m)
        self.ks = []                  # their slots, from the last plan
        self.passes = PointPasses()   # which points the stream has passed (their anchors streamed)
        self._asked_generation = 0    # passes.generation when the request in flight was submitted
        self.pending_points = None    # newest list not yet handed to the planner (coalesced)
        self.pending_new = False      # some message since the last splice made that list a new one
        self.pending_t = None         # when that list arrived (monotonic s: the lead of moving points)
        self.last_replan = -float('inf')
        self.restart_reason = ''      # non-empty: restart the episode from the measured pose
        self.jump_time = None         # when the measured arm last jumped (monotonic s), see JUMP_HOLD_S
        self.ik_seen = False
        self._reset_wanted = False    # a reset request waits for the planner
        self._streaming = False       # a target went out since the episode (re)started
        self._held_first = None       # (result, follow, generation): the episode's first plan, see _queue_plan
        self.step_index = 0
        self.last_step_ms = 0.0
        self.last_replan_ms = 0.0    # new points -> their plan collected, the last time
        self.step_seconds = deque(maxlen=10)    # planning times of the last steps (adaptive lookahead)
        self.splice_seconds = deque(maxlen=10)  # and of the last re-plans for new points
        self.tcp_trace = []
        self.last_trace_time = 0.0
        self.rejected = None          # (time, position, text) of the last rejected point

    def _init_io(self):
        cfg = self.cfg
        self.color = ColorInput(self, cfg.image_topic, cfg.image_transport,
                                lambda: (self.cfg.camera_width, self.cfg.camera_height))
        self.joint_states = PolledSubscription(self, JointState, cfg.joint_states_topic, qos.STATE, raw=True,
                                               on_error=lambda err: self._warn(
                                                   f'could not take a joint state: {err}', key='joint_take'))
        self.create_timer(JOINT_STATE_PERIOD_S, self._on_joint_timer)
        self.create_subscription(PointStamped, cfg.referring_point_topic, self._locked(self._on_point), qos.COMMANDS)
        self.create_subscription(DiagnosticStatus, cfg.ik_status_topic, self._on_ik_status, qos.LATCHED)
        self.create_subscription(Path, cfg.referring_path_topic, self._locked(self._on_path_bytes), qos.COMMANDS,
                                 raw=True)
        self.depth_input = None  # depth + camera_info only for checkpoints that observe point clouds
        if self.planner.info.encoder_type == 'points':
            from rev_ros.nodes.depth_input import DepthInput
            self.depth_input = DepthInput(self, lambda: self.frames, lambda: self.cfg.camera_timeout_s)
        if cfg.stream == 'thread':  # else the stream process publishes them (_make_player)
            self.target_pub = self.create_publisher(PoseStamped, cfg.target_pose_topic, qos.COMMANDS)
            self.gripper_pub = self.create_publisher(Float64, cfg.gripper_topic, qos.COMMANDS)
        if cfg.target_liveliness_s > 0:  # never publishes: ik_node watches its liveliness lease
            self.alive_pub = self.create_publisher(
                Empty, cfg.liveliness_topic, qos.with_liveliness(qos.COMMANDS, cfg.target_liveliness_s))
        self.anchors_pub = self.create_publisher(Path, cfg.anchors_topic, qos.LATCHED)
        self.markers_pub = self.create_publisher(MarkerArray, cfg.markers_topic, qos.LATCHED)
        self.status_pub = self.create_publisher(DiagnosticStatus, cfg.status_topic, qos.LATCHED)
        self.create_service(Trigger, topics.POLICY_RESET, self._locked(self._on_reset))
        self.create_service(Trigger, topics.POLICY_CLEAR_POINT, self._locked(self._on_clear))
        self.status_timer = self.create_timer(0.1, self._publish_status)

    # ---- inputs -------------------------------------------------------------------------
    def _on_ik_status(self, msg: DiagnosticStatus) -> None:
        """Keep ik_node's servo status word ('resyncing' holds the episode, see _hold_reason)."""
        word = next((kv.value for kv in msg.values if kv.key == 'status'), '')
        self.ik_state, self.ik_state_time = str(word)[:64], time.monotonic()

    def _teleported(self, q, stamp_s: float) -> bool:
        """True when the move from the last accepted joints to q (6,) rad is a teleport (a reset,
        a restarted driver), not motion this node missed while it was busy (its executor starved
        on a loaded machine): by the states' own stamps, some joint moved faster than
        TELEPORT_SPEED_RATIO times its command speed limit, or the stamps give no usable time
        (unstamped, or the clock went back, as a restarted simulator's does)."""
        dt = None if self.last_joint_stamp is None or self.q6 is None else stamp_s - self.last_joint_stamp
        if dt is None or dt <= 0.0:
            return True
        return float(np.max(np.abs(q - self.q6) / self.max_joint_speed)) / dt > TELEPORT_SPEED_RATIO

    def _on_joint_timer(self) -> None:
        """Read the newest /joint_states message every JOINT_STATE_PERIOD_S (the older ones are
        dropped unread). The arm streams at 200 Hz and the policy plans at 30 Hz; a callback
        per message cost the node about 0.9 ms of CPU each (rev_runtime.polled)."""
        raw = self.joint_states.take_latest()
        if raw is not None:
            self._on_joint_bytes(raw)

    def _on_joint_bytes(self, raw: bytes):
        """/joint_states as CDR bytes: deserialised and read (a malformed one is rejected)."""
        try:
            msg = deserialize_message(raw, JointState)
        except Exception as err:  # noqa: BLE001 - a malformed serialisation is bad input, not a crash
            self._warn(f'joint state rejected: not a sensor_msgs/JointState ({err})', key='joint_state')
            return
        self._on_joint_state(msg)

    def _on_joint_state(self, msg: JointState):
        try:
            q = joint_positions(msg, robot.ARM_JOINTS)
            gripper = joint_positions(msg, [robot.GRIPPER_JOINT])[0] if robot.GRIPPER_JOINT in msg.name else None
        except MessageError as err:
            self._warn(f'joint state rejected: {err}', key='joint_state')
            return
        verdict = self.joint_gate.check(np.asarray(q, dtype=float), time.monotonic())
        stamp = stamp_to_seconds(msg.header.stamp)
        if not verdict.accepted:  # NaN, beyond the limits, or faster than the joints can move
            if 'faster than the joints can move' in verdict.reason and self._jump_stamp is None:
                self._jump_stamp = stamp  # the arm was there already: the teleport is timed from here
            if not verdict.reason.startswith('waiting for consistent'):  # start-up confirmation: quiet
                self._warn(f'joint state rejected: {verdict.reason}', key='joint_state')
            return
        # a confirmed jump is timed by its first state, not by the confirming one: the gate's
        # confirmation (and a slow reset on a loaded machine) made a teleport look like fast motion
        jumped_at, self._jump_stamp = (self._jump_stamp if verdict.jumped else None), None
        tcp = self.kin.fk(q).as_vector()
        if self.tcp_pose is not None and self.episode_active:
            jump = float(np.linalg.norm(tcp[:3] - self.tcp_pose[:3]))
            if jump > self.cfg.arm_jump_m and self._teleported(np.asarray(q, dtype=float),
                                                               stamp if jumped_at is None else jumped_at):
                self.restart_reason = f'the arm jumped {jump * 100:.1f} cm (reset or restart)'
                self.jump_time = time.monotonic()
        self.tcp_pose, self.q6, self.last_joint_time = tcp, np.asarray(q, dtype=float), time.monotonic()
        self.last_joint_stamp = stamp
        if self.episode_active and getattr(self, 'player', None) is not None:  # a referring anchor waits for it
            self.player.send(('tcp', tcp[:3].copy(), self.last_joint_time))
        if gripper is not None and np.isfinite(gripper):
            self.gripper_m = float(gripper)
        now = time.monotonic()
        if self.episode_active and now - self.last_trace_time > 0.1:
            self.tcp_trace.append(self.tcp_pose[:3].copy())
            self.last_trace_time = now

    def _on_point(self, msg: PointStamped):
        point = self._accept(msg)
        if point is not None:
            self._set_points([point])

    def _on_path_bytes(self, raw: bytes):
        """A referring path as CDR bytes: sized up before it becomes Python objects."""
        limit = PATH_BYTES_PER_POSE * (self.cfg.max_path_points + 1)
        if len(raw) > limit:
            self._reject_path(f'referring path rejected: {len(raw)} bytes, more than max_path_points '
                              f'({self.cfg.max_path_points}) poses can take')
            return
        try:
            msg = deserialize_message(raw, Path)
        except Exception as err:  # noqa: BLE001 - a malformed serialisation is bad input, not a crash
            self._reject_path(f'referring path rejected: not a nav_msgs/Path ({err})')
            return
        self._on_path(msg)

    def _reject_path(self, text: str):
        self.rejected = (time.monotonic(), None, text)
        self._warn(text, key='invalid_path')
        self._publish_markers()

    def _on_path(self, msg: Path):
        if len(msg.poses) > self.cfg.max_path_points:
            self._reject_path(f'referring path rejected: {len(msg.poses)} poses, more than max_path_points '
                              f'({self.cfg.max_path_points})')
            return
        points = []
        for n, pose in enumerate(msg.poses):
            stamped = PointStamped(header=pose.header if pose.header.frame_id else msg.header)
            stamped.point.x, stamped.point.y, stamped.point.z = (pose.pose.position.x, pose.pose.position.y,
                                                                 pose.pose.position.z)
            point = self._accept(stamped, f'referring path point {n}')
            if point is None:
                return  # the whole path is rejected
            points.append(point)
        self._set_points(points)

    def _accept(self, msg: PointStamped, what: str = 'referring point'):
        """The point in base_frame (3,), or None after a rejection shown in the status and markers."""
        try:
            point = point_stamped_to_referring_point(msg, self.frames)
        except MessageError as err:
            hint = f'; {unknown_frame_hint(msg.header.frame_id)}' if 'unknown' in str(err) else ''
            self._reject(msg, f'{what} rejected: {err}{hint}', 'invalid_point')
            return None
        reason = check_workspace(point, self.cfg)
        if reason:
            self._reject(msg, f'{what} rejected: {reason}', 'out_of_workspace')
            return None
        return point

    def _reject(self, msg: PointStamped, text: str, key: str):
        p = np.array([msg.point.x, msg.point.y, msg.point.z], dtype=float)
        self.rejected = (time.monotonic(), p if np.all(np.isfinite(p)) and np.all(np.abs(p) < 100) else None, text)
        self._warn(text, key=key)
        self._publish_markers()

    def _set_points(self, points: list):
        """A new point list (latest wins): starts, re-plans, or waits for the next rev/reset."""
        same = len(points) == len(self.points) and all(
            np.linalg.norm(a - b) < 1e-6 for a, b in zip(points, self.points))
        new = len(points) != len(self.points) or any(
            np.linalg.norm(a - b) > self.cfg.retarget_m for a, b in zip(points, self.points))
        now = time.monotonic()
        if new:
            self.track.clear()
            self.player.send(('track', now, None))
        self.track.add(now, points)  # also a repeated position: a point that stops is seen stopping
        self.player.send(('track', now, np.asarray(points, dtype=float).reshape(-1, 3)))
        if same and self.pending_points is None:
            return
        if new:
            self.passes.new_list(len(points))
            self.ks = [None] * len(points)
            self.stream.stop_following()
            self.get_logger().info(f'referring points: {[np.round(p, 3).tolist() for p in points]}')
        self.points = list(points)
        self.status.note = ''
        if self.episode_active:
            self.pending_points, self.pending_t = list(points), time.monotonic()
            self.pending_new = self.pending_new or new
            if new:
                self.planner.preempt()  # a step for the old list is given up; the re-plan starts now
            self._replan_now()
        elif self.status.state == 'done' or not self._inputs_ready():
            self.status.note = 'referring point kept for the next rev/reset'
        else:
            self._start_episode()
        if new:
            self._publish_status()

    def _on_reset(self, _req, resp):
        ok = self._start_episode()
        resp.success, resp.message = ok, 'episode started' if ok else 'waiting for camera and joint states'
        return resp

    def _on_clear(self, _req, resp):
        self.points, self.ks = [], []
        self.passes.new_list(0)
        self.status.note = ''
        if self.episode_active:
            self.pending_points = []
        resp.success, resp.message = True, 'referring point cleared'
        return resp

    # ---- episode ------------------------------------------------------------------------
    def _inputs_ready(self) -> bool:
        depth_ok = self.depth_input is None or self.depth_input.depth is not None
        return self.color.rgb is not None and self.tcp_pose is not None and depth_ok

    def _start_episode(self, why: str = '') -> bool:
        """Restart from the measured pose with the current points (planned on the worker)."""
        if not self._inputs_ready():
            return False
        self.planner.invalidate()
        self.stream.clear()
        self._held_first = None
        self.pending_points, self.pending_new, self.restart_reason = None, False, ''
        self.passes.new_list(len(self.points))
        self.tcp_trace = []
        self.step_index = 0
        self.episode_active = True
        self.status.state, self.status.note = 'running', ''
        self._reset_wanted, self._streaming = True, False
        if why:
            self.get_logger().info(f'episode restarted from the measured pose: {why}')
        return True

    def _observation(self, target=None) -> LiveObservation:
        """Measured observation; with `target` the pose and gripper are that target's. Its time_s
        is when its chunk starts: after the queue (or the queue up to `target`) has streamed."""
        d = self.depth_input
        depth, camera = (d.depth, d.camera) if d is not None else (None, None)
        held = len(self._held_first[0].chunk) if self._held_first is not None else 0
        queued = len(self.stream) + held if target is None else next(
            (n + 1 for n, t in enumerate(self.stream.queue) if t.seq == target.seq), 0)
        start = time.monotonic() + queued / self.cfg.control_rate_hz
        if target is None:
            return LiveObservation(self.color.rgb, self.tcp_pose.copy(), self.gripper_m, self.q6, depth, camera, start)
        return LiveObservation(self.color.rgb, target.pose.copy(), target.opening_m, self.q6, depth, camera, start)

    def _hold_reason(self) -> tuple:
        """(state, text) of why the arm must be held now, or ('', '')."""
        now = time.monotonic()
        if self.last_joint_time is None or now - self.last_joint_time > self.cfg.joint_state_timeout_s:
            return 'holding_stale_joint_states', f'no joint states for {self.cfg.joint_state_timeout_s} s: holding'
        if self.ik_seen and self.count_publishers(self.cfg.ik_status_topic) == 0:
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
        if seen is None or now - seen > self.cfg.camera_timeout_s:
            return 'holding_stale_camera', f'no camera image for {self.cfg.camera_timeout_s} s: holding the arm'
        if self.depth_input is not None:
            return self.depth_input.hold_reason()
        return '', ''

    def _locked(self, callback):
        """`callback` run under the stream lock (every executor callback that touches the stream)."""
        @functools.wraps(callback)
        def run(*args):
            with self.lock:
                return callback(*args)
        return run

    def _on_timer(self):
        """Executor, at the control rate: start, hold, restart, collect plans, plan ahead, end
        the episode; then the player is told whether to stream."""
        self._timer_work()
        self._set_player_open(self.stream_open and self.episode_active)

    def _timer_work(self):
        self.stream_open = False
        if not self.ik_seen and self.count_publishers(self.cfg.ik_status_topic) > 0:
            self.ik_seen = True
        if self.planner.epoch != self._planner_epoch:  # the policy's state died with its process
            self._planner_epoch = self.planner.epoch
            self._warn('the planner process died and was replaced' + (
                ': the episode restarts from the measured pose' if self.episode_active else ''), key='planner')
            if self.episode_active:
                self.restart_reason = self.restart_reason or 'the planner process was restarted'
        if not self.episode_active:
            self._collect_plan()
            if self._inputs_ready() and self.status.state == 'waiting_for_inputs':
                if self.cfg.auto_start or self.points:
                    self._start_episode()
                else:
                    self.status.state, self.status.note = 'ready', READY_HINT
            return
        state, text = self._hold_reason()
        if state:
            if self.status.state != state:
                self._warn(text, key='hold')
            if state in PLANNING_HOLDS:
                self._plan_while_held(state)
            elif state not in ('holding_stale_camera', 'holding_stale_depth'):
                self.restart_reason = self.restart_reason or f'resuming after {state}'
            self.status.state = state
            return
        if self.status.state in PLANNING_HOLDS and self._moved_since_planned():
            self.restart_reason = self.restart_reason or f'the arm moved during {self.status.state}'
        if self.status.state.startswith('holding'):
            self.get_logger().info(f'{self.status.state} is over: resuming')
            self.status.clear('hold')
            self.status.state = 'running'
        if self.restart_reason:
            self._start_episode(self.restart_reason)
        self._collect_plan()
        self._submit()
        if not len(self.stream) and self.planner.done and not self.planner.busy and self.pending_points is None:
            self.episode_active = False
            self.status.state = 'done'
            if self.points and not self.passes.all_passed:
                self.status.note = 'referring point kept for the next rev/reset'
            self.get_logger().info('episode finished: last anchor reached')
            return
        self.stream_open = True
        if self.player.dry_ticks != self._dry_seen:
            self._dry_seen = self.player.dry_ticks
            self._warn(f'target stream ran dry waiting for a planning step (last {self.last_step_ms:.0f} ms, '
                       f'budget {self.cfg.step_budget_ms:.0f} ms)', key='budget')

    def _stream_tick(self):
        """Feed thread, at the control rate: learn which targets the player streamed (the
        points passed), give it a hold pose at the measured tcp before an episode's first plan,
        tell it whether a plan is coming, then keep the queue fed (_feed)."""
        with self.lock:
            streamed = self.stream.sync(self.player.last_seq)
            for seq in streamed:
                self.passes.streamed(seq)
            self._streaming = self._streaming or bool(streamed)
            waiting = (self.episode_active and (self.planner.busy or self._held_first is not None)
                       and not self._streaming and not self.stream.queue
                       and self.tcp_pose is not None)  # nothing queued yet this episode
            if waiting or self._player_hold:
                self._player_hold = waiting
                self.player.send(('hold', self.tcp_pose.copy() if waiting else None, self.gripper_m))
            self.player.check(self._player_open and bool(self.stream.queue))
            if self.planner.busy != self._player_expecting:
                self._player_expecting = self.planner.busy
                self.player.send(('expecting', self.planner.busy))
        self._feed()

    def _feed(self):
        """Stream thread, after publishing: collect a finished plan and ask for the next step
        once the queue is down to the lookahead, without waiting for the executor (behind a
        flood of joint states it is late, and the queue ran dry meanwhile)."""
        with self.lock:
            if self.stream_open and self.episode_active and len(self.stream) <= self._lookahead():
                self._replan_now(collect=True)

    def _on_stream_error(self, err):
        self.get_logger().error(f'target stream: {err!r}', throttle_duration_sec=1.0)

    def _on_plan_ready(self):
        """A plan is ready (guard condition from the planner thread): take it and hand the planner
        its next request now; targets are still published by the timer only."""
        self._replan_now(collect=True)

    def _plan_while_held(self, state: str) -> None:
        """Timer, in a PLANNING_HOLDS hold: restart the episode from the measured pose once, as
        the hold begins (or the arm jumps again), then collect and plan on (the stream stays
        closed). Planning waits for fresh camera frames, as the stream would."""
        if self.color.last_time is None or time.monotonic() - self.color.last_time > self.cfg.camera_timeout_s \
                or (self.depth_input is not None and self.depth_input.hold_reason()[0]):
            self.restart_reason = self.restart_reason or f'resuming after {state}'
            return
        if (self.restart_reason or self.status.state not in PLANNING_HOLDS) and not self._start_episode(
                self.restart_reason or f'{state}: planning from the measured pose meanwhile'):
            return
        self._collect_plan()
        self._submit()

    def _moved_since_planned(self) -> bool:
        """The measured tcp is more than RESUME_MOVED_M from where the episode's first plan started."""
        start = getattr(self, '_planned_from', None)
        return (start is None or self.tcp_pose is None
                or float(np.linalg.norm(self.tcp_pose[:3] - start)) > RESUME_MOVED_M)

    def _replan_now(self, collect: bool = False):
        """Collect a finished plan and submit the next request between timer ticks, while an
        episode runs and nothing holds the arm but an arm-side resync (the timer does the rest)."""
        hold = self._hold_reason()[0]
        if not self.episode_active or self.restart_reason or (hold and hold not in PLANNING_HOLDS):
            return
        if collect:
            self._collect_plan()
        self._submit()

    def _submit(self):
        """Hand the planner its next request (at most one in flight): reset, splice or step."""
        if self.planner.busy:
            return
        now = time.monotonic()
        self._asked_generation = self.passes.generation  # its anchors count only for this list
        if self._reset_wanted:
            self._reset_wanted = False
            self._planned_from = self.tcp_pose[:3].copy()
            self.planner.submit(self._observation(), 'reset', points=self.points)
            self.pending_points, self.pending_new = None, False  # planned through by this reset
        elif self.pending_points is not None and now - self.last_replan >= self.cfg.min_replan_interval_s:
            if self._held_first is not None:  # the episode's first plan: queue it now, splice into it
                held, self._held_first = self._held_first, None
                self._queue_plan(*held)
            target = self.stream.splice_point(self._splice_ahead())
            obs = self._observation(target)
            self.planner.submit(obs, 'splice', points=self.pending_points,
                                seq=None if target is None else target.seq, new=self.pending_new, t=self.pending_t)
            self._splice_timing = (self.pending_t, now)
            self.pending_points, self.pending_new, self.last_replan = None, False, now
        elif len(self.stream) <= self._lookahead() and not self.planner.done:
            self.planner.submit(self._observation())

    def _targets_during(self, seconds: float) -> int:
        """Targets streamed in `seconds` at the control rate, rounded up."""
        return int(np.ceil(max(seconds, 0.0) * self.cfg.control_rate_hz))

    def _lookahead(self) -> int:
        """Queued targets at which the next segment is planned (see adaptive_lookahead)."""
        if not self.cfg.adaptive_lookahead:
            return self.cfg.lookahead
        # before any step was timed, assume one takes the budget: the node's first steps ran
        # the stream dry (133 ms, once a stale stop) at a load of 3-5 with the fixed lookahead
        slowest = max(self.step_seconds, default=self.cfg.step_budget_ms / 1000.0)
        return max(self.cfg.lookahead, self._targets_during(LOOKAHEAD_MARGIN * slowest) + 2)

    def _splice_ahead(self) -> int:
        """How many queued targets ahead a re-plan for new points starts (its plan should be
        ready before the arm gets there)."""
        recent = max(self.splice_seconds, default=0.0) if self.cfg.adaptive_lookahead else 0.0
        seconds = max(recent, self.last_step_ms / 1000.0, 0.001) * (1.25 if recent else 1.0)
        return self._targets_during(seconds) + 1

    def _collect_plan(self):
        try:
            result = self.planner.poll()
        except Exception as err:  # a planning failure is reported, the node keeps running
            self._warn(f'planning failed: {err!r}', key='planning')
            return
        if result is None:
            return
        req = result.request
        if req.kind == 'splice' and result.segment is not None:
            arrived, submitted = getattr(self, '_splice_timing', (None, None))
            if arrived is not None:
                self.last_replan_ms = 1000.0 * (time.monotonic() - arrived)
                timings = getattr(result.segment, 'timings', None) or {}
                stages = ', '.join(f'{k[:-3]} {v:.0f}' for k, v in timings.items() if k != 'total_ms')
                out_at = getattr(self, '_early_anchors_at', None)
                anchors_out = f'anchors out {1000 * (out_at - arrived):.0f} ms, ' if out_at and out_at > arrived else ''
                self.get_logger().info(
                    f're-plan for new points: waited {1000 * (submitted - arrived):.0f} ms for the planner, '
                    f'planned in {1000 * result.seconds:.0f} ms ({stages} ms), {anchors_out}collected '
                    f'{1000 * (time.monotonic() - arrived):.0f} ms after the points arrived')
        if result.segment is not None:
            self.last_step_ms = 1000.0 * result.seconds
            (self.splice_seconds if req.kind == 'splice' else self.step_seconds).append(result.seconds)
        follow = self._follow_weights(result)
        held, self._held_first = self._held_first, None
        if req.kind == 'reset' or (req.kind == 'splice' and (req.seq is None or self.stream.last is None)):
            self.stream.clear()
            self.passes.forget_all()
            if req.kind == 'reset' and result.chunk and not self.planner.done:
                self._held_first = (result, follow, self._asked_generation)
                self._show(result.segment)
                return
            self._queue_plan(result, follow, self._asked_generation)
        elif req.kind == 'splice':
            if result.chunk:
                self.passes.forget_after(req.seq)
            self.stream.splice(req.seq, result.chunk, follow, reach_index(result.segment, len(result.chunk)))
            self._queue_plan(result, None, self._asked_generation, pushed=True)
        else:
            if held is not None:
                self._queue_plan(*held)
            self._queue_plan(result, follow, self._asked_generation)

    def _queue_plan(self, result, follow, generation, pushed: bool = False) -> None:
        """Queue a plan's chunk (unless `pushed`: spliced already) and watch its anchors.

        An episode's first plan (a reset) is held back until the next step is planned too
        (_collect_plan): queued alone it gave the stream one segment (8 targets, 0.27 s) to
        ride out the next planning step, which ran it dry at the start of episodes on the
        loaded machine (133 ms, once a stale stop); meanwhile the hold pose is streamed."""
        if not pushed:
            self.stream.push(result.chunk, follow, reach_index(result.segment, len(result.chunk)))
        segment = result.segment
        if segment is not None:
            self.passes.watch(segment, result.chunk, self.stream.queue, generation)
        self._show(segment)

    def _show(self, segment) -> None:
        """Make `segment` the plan shown (anchors, markers, status)."""
        if segment is not None:
            self.step_index = int(segment.i)
            self.ks = list(getattr(segment, 'ks', [segment.k]))
            self._plan_to_show = segment   # anchors and markers go out from the executor, not
            self._show_plan.trigger()      # from the stream thread that collected it (_feed)

    def _follow_weights(self, result):
        """The follow entries of each target of a plan (rev_ros.rollout.point_follow), or None."""
        if not self.cfg.follow_moving_points or result.segment is None or not result.chunk:
            return None
        return follow_weights(result.segment, [pose for pose, _ in result.chunk])

    # ---- outputs ------------------------------------------------------------------------
    def _publish_target(self, pose7, opening_m: float):
        stamp = self.get_clock().now().to_msg()
        self.target_pub.publish(pose7_to_pose_stamped(pose7, self.cfg.base_frame, stamp))
        self.gripper_pub.publish(Float64(data=float(opening_m)))

    def _on_early_anchors(self, anchors, _ks):
        """Planner thread: publish rev/anchors as soon as the global head is done (the local head
        and the splice follow); a failure is reported by _publish_plan's own publish."""
        try:
            stamp = self.get_clock().now().to_msg()
            self.anchors_pub.publish(viz.make_path(np.asarray(anchors)[:, :7], self.cfg.base_frame, stamp))
            self._early_anchors = np.asarray(anchors)[:, :7].copy()
            self._early_anchors_at = time.monotonic()
        except Exception:  # noqa: BLE001 - e.g. the node is shutting down
            self._early_anchors = None

    def _on_show_plan(self):
        """Executor: publish the anchors and markers of the plan collected last (outside the
        stream lock: building a MarkerArray with the tcp trace takes milliseconds)."""
        segment, self._plan_to_show = self._plan_to_show, None
        if segment is not None:
            self._publish_plan(segment)

    def _publish_plan(self, segment):
        stamp = self.get_clock().now().to_msg()
        anchors = np.asarray(segment.anchors)
        early, self._early_anchors = getattr(self, '_early_anchors', None), None
        if early is None or not np.array_equal(early, anchors[:, :7]):
            self.anchors_pub.publish(viz.make_path(anchors[:, :7], self.cfg.base_frame, stamp))
        self._anchor_positions = anchors[:, :3]
        self._publish_markers(segment.k)

    def _publish_markers(self, highlight=None):
        """Anchors (slot of the current point highlighted), every point with its k, the tcp
        path, and the last rejected point with the reason (kept while it is on the status)."""
        stamp, frame = self.get_clock().now().to_msg(), self.cfg.base_frame
        markers = []
        anchors = getattr(self, '_anchor_positions', None)
        if anchors is not None:
            markers.append(viz.anchors_marker(anchors, highlight=highlight, frame_id=frame, stamp=stamp))
        for j, p in enumerate(self.points):
            k = self.ks[j] if j < len(self.ks) else None
            passed = j < len(self.passes.passed) and self.passes.passed[j]
            markers.append(viz.referring_point_marker(p, frame, stamp, rgba=viz.GREEN if passed else viz.RED,
                                                      marker_id=j))
            label = f'{j + 1}: k = {"-" if k is None else k}' if len(self.points) > 1 else f'k = {k}'
            markers.append(viz.text_marker(label + (' (passed)' if passed else ''), p + np.array([0, 0, 0.04]),
                                           frame, stamp, marker_id=j))
        if len(self.tcp_trace) >= 2:
            markers.append(viz.tcp_path_marker(np.asarray(self.tcp_trace), frame, stamp))
        if self.rejected is not None and time.monotonic() - self.rejected[0] <= self.status.hold_s \
                and self.rejected[1] is not None:
            markers.append(viz.text_marker(self.rejected[2], self.rejected[1], frame, stamp,
                                           rgba=viz.ORANGE, marker_id=REJECTED_MARKER_ID))
        if markers:
            self.markers_pub.publish(viz.make_marker_array(*markers, clear_first=True))

    def _publish_status(self):
        points = [np.round(p, 4).tolist() for p in self.points]
        values = {
            'state': self.status.state, 'episode_step': self.step_index, 'last_step_ms': round(self.last_step_ms, 1),
            'last_replan_ms': round(self.last_replan_ms, 1),
            'referring_point': '' if not points else points[0],
            'k': '' if not self.ks or self.ks[0] is None else self.ks[0],
            'referring_points': '' if not points else points,
            'ks': '' if not self.ks else ['-' if k is None else k for k in self.ks],
            'passed': '' if not self.passes.passed else self.passes.passed,
            'queued_targets': len(self.stream), 'dry_ticks': self.player.dry_ticks, 'checkpoint': self.checkpoint,
            'hint': self.status.note, 'warnings': '; '.join(self.status.active().values()),
        }
        self.status_pub.publish(make_status(NAME, self.status.level(), self.status.message(), values))

    def _warn(self, text: str, key: str = 'input'):
        """Put a warning on the status board (published now), logged at most once a second per kind."""
        if self.status.warn(key, text):
            self.get_logger().warning(text)
        self._publish_status()

    def destroy_node(self):
        """Stop the feed thread, the player and the planner, then destroy the node."""
        self.feeder.stop()
        self.player.stop()
        self.planner.stop()
        return super().destroy_node()


def main(args=None):
    """Entry point of `ros2 run rev_ros policy_node` (exit code 1 when the checkpoint is unusable)."""
    # the stream thread waits for the interpreter lock at most this long when it wakes (Python's
    # default is 5 ms, and the executor thread holds it through a flood of joint states)
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    return run_node(NAME, __doc__, PolicyNodeConfig(), PolicyNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
