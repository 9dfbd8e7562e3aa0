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
(holding_arm_jumped, up to live_inputs.JUMP_HOLD_S) until ik_node ramps its command to the
measured joints. Through that hold and holding_arm_resyncing (PLANNING_HOLDS) planning goes on
from the measured pose, so a point then gets its plan (rev/anchors) at once and the stream starts
from a full queue. A point while `ready` starts the episode; one after `done` is kept for the
next rev/reset; a new point list gives up a running step for the old one (preempt).

The policy plans in a child process (PlannerProcess; `planner:=thread`: a thread of this one)
and a StreamPlayer publishes the targets in another (rev_ros.nodes.stream_process; `stream:=thread`),
so neither waits for this node's interpreter lock. The node keeps the parameters, services,
timers and the wiring of four parts that need no DDS:

* LiveInputs (live_inputs): joint states, ik_node's status, camera and depth, the hold reasons;
* PointInbox (point_inbox): points and paths checked, the list in force and the one waiting for
  the planner (a list moved by at most `retarget_m` per point keeps its slots; the latest wins);
* SegmentFeeder (rev_ros.rollout.segment_feeder): plans `lookahead` targets ahead (earlier with
  `adaptive_lookahead`), splices a re-plan for new points in after a target still ahead with no
  jump (at most one per `min_replan_interval_s`), keeps the player told; run by a feed thread and
  the executor's timer under one lock;
* PolicyView (policy_view): rev/anchors (as soon as the global head is done), markers, status.
"""
import functools
import sys
import threading

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty, Float64
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from rev_msgs_py import qos, topics
from rev_msgs_py.geometry import pose7_to_pose_stamped
from rev_msgs_py.params import declare_from_dataclass, watch_parameters
from rev_runtime.executors import ThreadWake
from rev_runtime.polled import PolledSubscription
from rev_ros.arm import robot
from rev_ros.nodes.color_input import ColorInput
from rev_ros.nodes.live_inputs import PLANNING_HOLDS, LiveInputs
from rev_ros.nodes.point_inbox import PointInbox
from rev_ros.nodes.policy_config import (RANGES, PolicyNodeConfig, check_config, controller_config, gripper_guard_of,
                                         known_frames, policy_spec, read_only_names)
from rev_ros.nodes.policy_view import PolicyView, ViewFacts
from rev_ros.nodes.runner import run_node
from rev_ros.nodes.status_board import StatusBoard
from rev_ros.rollout.periodic import PeriodicThread, refused_scheduling
from rev_ros.rollout.planner_thread import PlannerThread
from rev_ros.rollout.segment_feeder import SegmentFeeder
from rev_ros.rollout.target_stream import TargetStream

NAME = 'policy_node'
READY_HINT = 'call rev/reset or publish a referring point to start'
SWITCH_INTERVAL_S = 0.001  # sys.setswitchinterval of the node process (see main)
JOINT_STATE_PERIOD_S = 0.02  # /joint_states is read every this many s, its newest message (_on_joint_timer)


class PolicyNode(Node):
    """Thin adapter: topics <-> PolicyController (rev_core.RevPolicy) in a PlannerProcess or a PlannerThread."""

    def __init__(self, policy=None):
        super().__init__(NAME)
        defaults = PolicyNodeConfig()
        self.cfg = declare_from_dataclass(self, defaults, read_only=read_only_names(defaults), ranges=RANGES)
        reason = check_config(self.cfg)
        if reason:
            raise ValueError(f'bad parameters: {reason}')
        self.frames = known_frames(self.cfg)
        from rev_ros.arm.joint_gate import JointStateGate
        from rev_ros.arm.kinematics import PiperKinematics
        from rev_ros.arm.motion import load_motion_limits
        self.kin = PiperKinematics()
        self.joint_gate = JointStateGate(self.kin.lower, self.kin.upper, robot.ARM_MAX_VELOCITY)  # as ik_node's
        self.max_joint_speed = np.asarray(load_motion_limits().max_velocity, dtype=float)
        # a finished plan wakes the executor at once (collected then, not at the next tick)
        self._plan_ready = ThreadWake(self, self._locked(lambda: self.feeder.replan_now(collect=True)))
        self._show_plan = ThreadWake(self, lambda: self.view.on_show_plan())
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
        self.feeder.attach(self.player)
        self.feeder.send_follow(self.cfg)
        refused = refused_scheduling(self.cfg.stream_priority, self.player.scheduling)
        if refused:
            self.get_logger().warning(f'target stream: {refused}')
        # keeps the queue fed and learns what was streamed (the player publishes the targets; a
        # stream process's reports also run the feeder's tick at once, on its reader thread)
        self.feed_thread = PeriodicThread(1.0 / self.cfg.control_rate_hz, self.feeder.tick, name='policy_stream_feed',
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
        return StreamProcess(spec, on_restart=self._refill_player, on_report=self.feeder.tick)

    def _refill_player(self) -> list:
        """A new stream process (the old one died): the commands that give it the queue."""
        with self.lock:
            self._warn('the target stream process died and was replaced', key='stream')
            return [('append', list(self.feeder.stream.queue))]

    def _make_planner(self, policy=None):
        """The planner (`planner` parameter): the policy in a child process, or on a thread of
        this one (always for a `policy` object given to the constructor)."""
        from rev_ros.rollout.policy_loading import build_controller
        spec = policy_spec(self.cfg)
        self.checkpoint = spec.checkpoint
        if policy is None and self.cfg.planner == 'process':
            from rev_ros.rollout.planner_process import PlannerProcess
            return PlannerProcess(spec, on_result=self._plan_ready.trigger, on_anchors=self._on_early_anchors)
        controller, info = build_controller(spec, policy)
        if info.early_anchors:  # the plan is shown once the GDH is done
            controller.policy.on_anchors = self._on_early_anchors
        return PlannerThread(controller, on_result=self._plan_ready.trigger, info=info)

    def _apply_config(self, cfg):
        """A live parameter change (validated by check_config) takes effect now."""
        self.cfg = cfg
        self.frames = known_frames(cfg)
        self.feeder.send_follow(cfg)
        self.planner.configure_controller(controller_config(cfg))
        self.planner.configure(ddim_steps=cfg.ddim_steps or self.default_ddim_steps,
                               tpp_every=cfg.tpp_every or None, interpolator=cfg.interpolator,
                               retarget_m=cfg.retarget_m, gripper_guard=gripper_guard_of(cfg))

    def _init_state(self):
        self.checkpoint = getattr(self, 'checkpoint', '(given)')
        self.default_ddim_steps = self.planner.info.ddim_steps
        # the feed thread pops targets while the executor plans, splices and holds: both under
        # this lock; the executor opens the stream (running, nothing holds the arm) or closes it
        self.lock = threading.RLock()
        self.status = StatusBoard()
        self.episode_active = False
        self.restart_reason = ''      # non-empty: restart the episode from the measured pose
        self.inbox = PointInbox(lambda: self.cfg, lambda: self.frames, self._warn, self._set_points,
                                lambda: self.view.show_markers(), lambda command: self.player.send(command))

    def _init_io(self):
        cfg = self.cfg
        color = ColorInput(self, cfg.image_topic, cfg.image_transport,
                           lambda: (self.cfg.camera_width, self.cfg.camera_height))
        depth = None  # depth + camera_info only for checkpoints that observe point clouds
        if self.planner.info.encoder_type == 'points':
            from rev_ros.nodes.depth_input import DepthInput
            depth = DepthInput(self, lambda: self.frames, lambda: self.cfg.camera_timeout_s)
        self.inputs = LiveInputs(
            lambda: self.cfg, color, depth, lambda q: self.kin.fk(q).as_vector(), self.joint_gate, self.max_joint_speed,
            self._warn, lambda: self.count_publishers(self.cfg.ik_status_topic), lambda: self.episode_active,
            self._on_jump, self._on_tcp)
        self.joint_states = PolledSubscription(self, JointState, cfg.joint_states_topic, qos.STATE, raw=True,
                                               on_error=lambda err: self._warn(
                                                   f'could not take a joint state: {err}', key='joint_take'))
        self.create_timer(JOINT_STATE_PERIOD_S, self._on_joint_timer)
        self.create_subscription(PointStamped, cfg.referring_point_topic, self._locked(self.inbox.on_point),
                                 qos.COMMANDS)
        self.create_subscription(DiagnosticStatus, cfg.ik_status_topic, self.inputs.on_ik_status, qos.LATCHED)
        self.create_subscription(Path, cfg.referring_path_topic, self._locked(self.inbox.on_path_bytes),
                                 qos.COMMANDS, raw=True)
        if cfg.stream == 'thread':  # else the stream process publishes them (_make_player)
            self.target_pub = self.create_publisher(PoseStamped, cfg.target_pose_topic, qos.COMMANDS)
            self.gripper_pub = self.create_publisher(Float64, cfg.gripper_topic, qos.COMMANDS)
        if cfg.target_liveliness_s > 0:  # never publishes: ik_node watches its liveliness lease
            self.alive_pub = self.create_publisher(
                Empty, cfg.liveliness_topic, qos.with_liveliness(qos.COMMANDS, cfg.target_liveliness_s))
        self.anchors_pub = self.create_publisher(Path, cfg.anchors_topic, qos.LATCHED)
        self.markers_pub = self.create_publisher(MarkerArray, cfg.markers_topic, qos.LATCHED)
        self.status_pub = self.create_publisher(DiagnosticStatus, cfg.status_topic, qos.LATCHED)
        self.view = PolicyView(NAME, lambda: self.cfg.base_frame, lambda: self.get_clock().now().to_msg(),
                               self.anchors_pub.publish, self.markers_pub.publish, self.status_pub.publish,
                               self.status, self._facts, self._show_plan.trigger)
        self.feeder = SegmentFeeder(self.planner, TargetStream(), self.inbox, self.inputs, lambda: self.cfg,
                                    lambda: self.episode_active, self._may_plan, self.view.show,
                                    lambda: self.view.early_anchors_at, self.get_logger().info, self._warn, self.lock)
        self.create_service(Trigger, topics.POLICY_RESET, self._locked(self._on_reset))
        self.create_service(Trigger, topics.POLICY_CLEAR_POINT, self._locked(self._on_clear))
        self.status_timer = self.create_timer(0.1, self.view.show_status)

    def _on_joint_timer(self) -> None:
        """Read the newest /joint_states message every JOINT_STATE_PERIOD_S (the older ones are
        dropped unread). The arm streams at 200 Hz and the policy plans at 30 Hz; a callback
        per message cost the node about 0.9 ms of CPU each (rev_runtime.polled)."""
        raw = self.joint_states.take_latest()
        if raw is not None:
            self.inputs.on_joint_bytes(raw)

    def _on_jump(self, reason: str) -> None:  # the measured arm jumped: the episode restarts from it
        self.restart_reason = reason

    def _on_tcp(self, tcp, t: float) -> None:
        if getattr(self, 'player', None) is not None:  # a referring anchor waits for it
            self.player.send(('tcp', tcp, t))

    def _set_points(self, points: list):
        """A new point list (latest wins): starts, re-plans, or waits for the next rev/reset."""
        new = self.inbox.offer(points)
        if new is None:
            return
        if new:
            self.feeder.new_list(len(points))
            self.view.ks = [None] * len(points)
            self.get_logger().info(f'referring points: {[np.round(p, 3).tolist() for p in points]}')
        self.status.note = ''
        if self.episode_active:
            self.inbox.queue(points, new)
            if new:
                self.planner.preempt()  # a step for the old list is given up; the re-plan starts now
            self.feeder.replan_now()
        elif self.status.state == 'done' or not self.inputs.ready():
            self.status.note = 'referring point kept for the next rev/reset'
        else:
            self._start_episode()
        if new:
            self.view.show_status()

    def _on_reset(self, _req, resp):
        ok = self._start_episode()
        resp.success, resp.message = ok, 'episode started' if ok else 'waiting for camera and joint states'
        return resp

    def _on_clear(self, _req, resp):
        self.inbox.clear(self.episode_active)
        self.view.ks = []
        self.feeder.passes.new_list(0)
        self.status.note = ''
        resp.success, resp.message = True, 'referring point cleared'
        return resp

    def _start_episode(self, why: str = '') -> bool:
        """Restart from the measured pose with the current points (planned on the worker)."""
        if not self.inputs.ready():
            return False
        self.feeder.restart(len(self.inbox.points))
        self.inbox.drop_pending()
        self.restart_reason = ''
        self.inputs.tcp_trace = []
        self.view.step_index = 0
        self.episode_active = True
        self.status.state, self.status.note = 'running', ''
        if why:
            self.get_logger().info(f'episode restarted from the measured pose: {why}')
        return True

    def _may_plan(self) -> bool:
        """A plan may be collected and asked for between timer ticks: an episode runs and nothing
        holds the arm but an arm-side resync (PLANNING_HOLDS)."""
        hold = self.inputs.hold_reason()[0]
        return bool(self.episode_active and not self.restart_reason and (not hold or hold in PLANNING_HOLDS))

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
        self.feeder.set_open(self.feeder.stream_open and self.episode_active)

    def _timer_work(self):
        feeder, status = self.feeder, self.status
        feeder.stream_open = False
        self.inputs.watch_ik()
        if self.planner.epoch != self._planner_epoch:  # the policy's state died with its process
            self._planner_epoch = self.planner.epoch
            self._warn('the planner process died and was replaced' + (
                ': the episode restarts from the measured pose' if self.episode_active else ''), key='planner')
            if self.episode_active:
                self.restart_reason = self.restart_reason or 'the planner process was restarted'
        if not self.episode_active:
            feeder.collect()
            if self.inputs.ready() and status.state == 'waiting_for_inputs':
                if self.cfg.auto_start or self.inbox.points:
                    self._start_episode()
                else:
                    status.state, status.note = 'ready', READY_HINT
            return
        state, text = self.inputs.hold_reason()
        if state:
            if status.state != state:
                self._warn(text, key='hold')
            if state in PLANNING_HOLDS:
                self._plan_while_held(state)
            elif state not in ('holding_stale_camera', 'holding_stale_depth'):
                self.restart_reason = self.restart_reason or f'resuming after {state}'
            status.state = state
            return
        if status.state in PLANNING_HOLDS and feeder.moved_since_planned():
            self.restart_reason = self.restart_reason or f'the arm moved during {status.state}'
        if status.state.startswith('holding'):
            self.get_logger().info(f'{status.state} is over: resuming')
            status.clear('hold')
            status.state = 'running'
        if self.restart_reason:
            self._start_episode(self.restart_reason)
        feeder.collect()
        feeder.submit()
        if feeder.finished():
            self.episode_active = False
            status.state = 'done'
            if self.inbox.points and not feeder.passes.all_passed:
                status.note = 'referring point kept for the next rev/reset'
            self.get_logger().info('episode finished: last anchor reached')
            return
        feeder.stream_open = True
        feeder.check_dry()

    def _plan_while_held(self, state: str) -> None:
        """Timer, in a PLANNING_HOLDS hold: restart the episode from the measured pose once, as
        the hold begins (or the arm jumps again), then collect and plan on (the stream stays
        closed). Planning waits for fresh camera frames, as the stream would."""
        if self.inputs.frames_stale():
            self.restart_reason = self.restart_reason or f'resuming after {state}'
            return
        if (self.restart_reason or self.status.state not in PLANNING_HOLDS) and not self._start_episode(
                self.restart_reason or f'{state}: planning from the measured pose meanwhile'):
            return
        self.feeder.collect()
        self.feeder.submit()

    def _on_stream_error(self, err):
        self.get_logger().error(f'target stream: {err!r}', throttle_duration_sec=1.0)

    def _publish_target(self, pose7, opening_m: float):
        stamp = self.get_clock().now().to_msg()
        self.target_pub.publish(pose7_to_pose_stamped(pose7, self.cfg.base_frame, stamp))
        self.gripper_pub.publish(Float64(data=float(opening_m)))

    def _on_early_anchors(self, anchors, ks):  # the planner is made before the view
        self.view.on_early_anchors(anchors, ks)

    def _facts(self) -> ViewFacts:
        """What the markers and the status show, from the parts now."""
        f = self.feeder
        return ViewFacts(self.inbox.points, f.passes.passed, self.inputs.tcp_trace, self.inbox.rejected, len(f.stream),
                         self.player.dry_ticks, f.last_step_ms, f.last_replan_ms, self.checkpoint)

    def _warn(self, text: str, key: str = 'input'):
        """Put a warning on the status board (published now), logged at most once a second per kind."""
        if self.status.warn(key, text):
            self.get_logger().warning(text)
        self.view.show_status()

    def destroy_node(self):
        """Stop the feed thread, the player and the planner, then destroy the node."""
        self.feed_thread.stop()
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
