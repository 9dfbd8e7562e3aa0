"""policy_node: the ReV closed loop on live topics.

Subscribes the camera, /joint_states and /referring_point; streams the planned fine segment as
/rev/target_pose + /rev/gripper_cmd at the control rate; publishes the anchor plan
(/rev/anchors), RViz markers (/rev/markers) and a status (/rev/policy_status).

Planning runs on a worker thread, started `lookahead` targets before the current segment runs
out, so streaming never stalls between segments. A new or moved referring point drops the
not-yet-streamed targets and re-plans from the current pose (the policy resets its anchor
history and re-predicts the temporal slot k).
"""
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from rev_msgs_py import qos, topics, viz
from rev_msgs_py.errors import MessageError
from rev_msgs_py.geometry import point_stamped_to_referring_point, pose7_to_pose_stamped
from rev_msgs_py.image import to_rgb
from rev_msgs_py.joint_state import joint_positions
from rev_msgs_py.status import make_status
from rev_ros.arm import robot
from rev_ros.nodes.params import declare_from_dataclass, run_node
from rev_ros.nodes.policy_config import PolicyNodeConfig, check_workspace, default_checkpoint, known_frames
from rev_ros.nodes.status_board import StatusBoard
from rev_ros.rollout.planner_thread import PlannerThread

NAME = 'policy_node'


@dataclass
class LiveObservation:
    """What the controller sees: latest camera frame and robot state."""

    rgb: np.ndarray
    tcp_pose: np.ndarray
    gripper_m: float


class PolicyNode(Node):
    """Thin adapter: topics <-> PolicyController (rev_core.RevPolicy)."""

    def __init__(self, policy=None):
        super().__init__(NAME)
        self.cfg = declare_from_dataclass(self, PolicyNodeConfig())
        self.frames = known_frames(self.cfg)
        from rev_ros.arm.kinematics import PiperKinematics
        from rev_ros.rollout.policy_controller import PolicyController
        self.kin = PiperKinematics()
        self.controller = PolicyController(policy or self._load_policy())
        self.planner = PlannerThread(self.controller)
        self._init_state()
        self._init_io()
        self.timer = self.create_timer(1.0 / self.cfg.control_rate_hz, self._on_timer)
        self.get_logger().info(f'ready: checkpoint {self.checkpoint}, streaming at {self.cfg.control_rate_hz} Hz')

    def _load_policy(self):
        from rev_core.policy import RevPolicy
        self.checkpoint = self.cfg.checkpoint or default_checkpoint()
        return RevPolicy.from_checkpoint(
            self.checkpoint, device=self.cfg.device, ddim_steps=self.cfg.ddim_steps or None,
            tpp_every=self.cfg.tpp_every or None, interpolator=self.cfg.interpolator)

    def _init_state(self):
        self.checkpoint = getattr(self, 'checkpoint', '(given)')
        self.rgb = None
        self.last_image_time = None
        self.tcp_pose = None
        self.gripper_m = robot.GRIPPER_MAX_M
        self.targets = []
        self.status = StatusBoard()
        self.episode_active = False
        self.point = None
        self.k = None
        self.step_index = 0
        self.last_step_ms = 0.0
        self.tcp_trace = []
        self.last_trace_time = 0.0

    def _init_io(self):
        cfg = self.cfg
        self.create_subscription(Image, cfg.image_topic, self._on_image, qos.SENSOR_DATA)
        self.create_subscription(JointState, cfg.joint_states_topic, self._on_joint_state, qos.STATE)
        self.create_subscription(PointStamped, cfg.referring_point_topic, self._on_point, qos.COMMANDS)
        self.target_pub = self.create_publisher(PoseStamped, cfg.target_pose_topic, qos.COMMANDS)
        self.gripper_pub = self.create_publisher(Float64, cfg.gripper_topic, qos.COMMANDS)
        self.anchors_pub = self.create_publisher(Path, cfg.anchors_topic, qos.LATCHED)
        self.markers_pub = self.create_publisher(MarkerArray, cfg.markers_topic, qos.LATCHED)
        self.status_pub = self.create_publisher(DiagnosticStatus, cfg.status_topic, qos.LATCHED)
        self.create_service(Trigger, topics.POLICY_RESET, self._on_reset)
        self.create_service(Trigger, topics.POLICY_CLEAR_POINT, self._on_clear)
        self.status_timer = self.create_timer(0.1, self._publish_status)

    # ---- inputs -------------------------------------------------------------------------
    def _on_image(self, msg: Image):
        try:
            self.rgb = to_rgb(msg)
        except MessageError as err:
            self._warn(f'camera image rejected: {err}')
            return
        self.last_image_time = time.monotonic()

    def _on_joint_state(self, msg: JointState):
        try:
            q = joint_positions(msg, robot.ARM_JOINTS)
            gripper = joint_positions(msg, [robot.GRIPPER_JOINT])[0] if robot.GRIPPER_JOINT in msg.name else None
        except MessageError as err:
            self._warn(f'joint state rejected: {err}')
            return
        if not np.all(np.isfinite(q)):
            self._warn('joint state rejected: non-finite positions')
            return
        self.tcp_pose = self.kin.fk(q).as_vector()
        if gripper is not None and np.isfinite(gripper):
            self.gripper_m = float(gripper)
        now = time.monotonic()
        if self.episode_active and now - self.last_trace_time > 0.1:
            self.tcp_trace.append(self.tcp_pose[:3].copy())
            self.last_trace_time = now

    def _on_point(self, msg: PointStamped):
        try:
            point = point_stamped_to_referring_point(msg, self.frames)
        except MessageError as err:
            self._warn(f'referring point rejected: {err}', key='invalid_point')
            return
        reason = check_workspace(point, self.cfg)
        if reason:
            self._warn(f'referring point rejected: {reason}', key='out_of_workspace')
            return
        if self.point is not None and np.linalg.norm(point - self.point) < 0.01:
            return  # the same point again: keep the current plan and slot
        self.point = point
        with self.planner.lock:
            self.controller.set_referring_point(point)
        self._replan('new referring point')
        self.get_logger().info(f'referring point accepted: {np.round(point, 3).tolist()} in {self.cfg.base_frame}')

    def _on_reset(self, _req, resp):
        ok = self._start_episode()
        resp.success, resp.message = ok, 'episode started' if ok else 'waiting for camera and joint states'
        return resp

    def _on_clear(self, _req, resp):
        self.point = None
        self.k = None
        with self.planner.lock:
            self.controller.set_referring_point(None)
        self._replan('referring point cleared')
        resp.success, resp.message = True, 'referring point cleared'
        return resp

    # ---- episode ------------------------------------------------------------------------
    def _inputs_ready(self) -> bool:
        return self.rgb is not None and self.tcp_pose is not None

    def _start_episode(self) -> bool:
        if not self._inputs_ready():
            return False
        self.planner.invalidate()
        with self.planner.lock:
            self.controller.reset(self._observation())
        self.targets = []
        self.tcp_trace = []
        self.step_index = 0
        self.episode_active = True
        self.status.state = 'running'
        return True

    def _replan(self, why: str):
        """Drop not-yet-streamed targets; the next timer tick plans from the current pose."""
        if not self.episode_active:
            return
        self.planner.invalidate()
        self.targets = []
        self.get_logger().info(f're-planning: {why}')

    def _observation(self) -> LiveObservation:
        return LiveObservation(rgb=self.rgb, tcp_pose=self.tcp_pose.copy(), gripper_m=self.gripper_m)

    def _camera_stale(self) -> bool:
        return self.last_image_time is None or time.monotonic() - self.last_image_time > self.cfg.camera_timeout_s

    def _on_timer(self):
        if not self.episode_active:
            if self.cfg.auto_start and self.status.state == 'waiting_for_inputs' and self._inputs_ready():
                self._start_episode()
            return
        if self._camera_stale():
            if self.status.state != 'holding_stale_camera':
                self._warn(f'no camera image for {self.cfg.camera_timeout_s} s: holding the arm', key='stale')
            self.status.state = 'holding_stale_camera'
            return
        if self.status.state == 'holding_stale_camera':
            self.get_logger().info('camera images are back: resuming')
            self.status.clear('stale')
            self.status.state = 'running'
        self._collect_plan()
        if len(self.targets) <= self.cfg.lookahead and not self.planner.busy and not self.controller.done:
            self.planner.submit(self._observation())
        if self.targets:
            self._publish_target(*self.targets.pop(0))
        elif self.controller.done and not self.planner.busy:
            self.episode_active = False
            self.status.state = 'done'
            self.get_logger().info('episode finished: last anchor reached')

    def _collect_plan(self):
        try:
            result = self.planner.poll()
        except Exception as err:  # a planning failure is reported, the node keeps running
            self._warn(f'planning failed: {err!r}', key='planning')
            return
        if result is None:
            return
        chunk, segment, seconds = result
        self.targets.extend(chunk)
        self.last_step_ms = 1000.0 * seconds
        if self.last_step_ms > self.cfg.step_budget_ms:
            self._warn(f'planning step took {self.last_step_ms:.0f} ms (budget {self.cfg.step_budget_ms:.0f} ms)',
                       key='budget')
        if segment is not None:
            self.step_index = int(segment.i)
            self.k = None if segment.k is None else int(segment.k)
            self._publish_plan(segment)

    # ---- outputs ------------------------------------------------------------------------
    def _publish_target(self, pose7, opening_m):
        stamp = self.get_clock().now().to_msg()
        self.target_pub.publish(pose7_to_pose_stamped(pose7, self.cfg.base_frame, stamp))
        self.gripper_pub.publish(Float64(data=float(opening_m)))

    def _publish_plan(self, segment):
        stamp = self.get_clock().now().to_msg()
        anchors = np.asarray(segment.anchors)
        self.anchors_pub.publish(viz.make_path(anchors[:, :7], self.cfg.base_frame, stamp))
        markers = [viz.anchors_marker(anchors[:, :3], highlight=self.k, frame_id=self.cfg.base_frame, stamp=stamp)]
        if self.point is not None:
            markers.append(viz.referring_point_marker(self.point, self.cfg.base_frame, stamp))
            markers.append(viz.text_marker(f'k = {self.k}', self.point + np.array([0, 0, 0.04]),
                                           self.cfg.base_frame, stamp))
        if len(self.tcp_trace) >= 2:
            markers.append(viz.tcp_path_marker(np.asarray(self.tcp_trace), self.cfg.base_frame, stamp))
        self.markers_pub.publish(viz.make_marker_array(*markers, clear_first=True))

    def _publish_status(self):
        values = {
            'state': self.status.state, 'episode_step': self.step_index, 'last_step_ms': round(self.last_step_ms, 1),
            'referring_point': '' if self.point is None else np.round(self.point, 4).tolist(),
            'k': '' if self.k is None else self.k, 'queued_targets': len(self.targets),
            'checkpoint': self.checkpoint, 'warnings': '; '.join(self.status.active().values()),
        }
        self.status_pub.publish(make_status(NAME, self.status.level(), self.status.message(), values))

    def _warn(self, text: str, key: str = 'input'):
        """Put a warning on the status board (published now), logged at most once a second per kind."""
        if self.status.warn(key, text):
            self.get_logger().warning(text)
        self._publish_status()

    def destroy_node(self):
        """Stop the planner thread, then destroy the node."""
        self.planner.stop()
        return super().destroy_node()


def main(args=None):
    """Entry point of `ros2 run rev_ros policy_node` (exit code 1 when the checkpoint is unusable)."""
    return run_node(NAME, __doc__, PolicyNodeConfig(), PolicyNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
