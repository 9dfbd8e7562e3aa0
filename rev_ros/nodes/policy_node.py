"""policy_node: the ReV closed loop on live topics.

Subscribes the camera, /joint_states and /referring_point; streams the planned fine segment as
/rev/target_pose + /rev/gripper_cmd at the control rate; publishes the anchor plan
(/rev/anchors), RViz markers (/rev/markers) and a status (/rev/policy_status).

Planning runs on a worker thread, started `lookahead` targets before the current segment runs
out, so streaming never stalls between segments. A new or moved referring point drops the
not-yet-streamed targets and re-plans from the current pose (the policy resets its anchor
history and re-predicts the temporal slot k).
"""
import queue
import threading
import time
from dataclasses import dataclass, field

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
from rev_msgs_py.geometry import point_stamped_to_referring_point, pose7_to_pose_stamped, transform_matrix
from rev_msgs_py.image import to_rgb
from rev_msgs_py.joint_state import joint_positions
from rev_msgs_py.status import make_status
from rev_ros import robot
from rev_ros.nodes.params import declare_from_dataclass, run_node
from rev_ros.paths import checkpoint_path

NAME = 'policy_node'


@dataclass
class PolicyNodeConfig:
    """ROS parameters of policy_node.

    Args:
        checkpoint: checkpoint directory (safetensors + config.json); default: the bundled one.
        device: torch device for inference.
        ddim_steps: denoising steps at inference (0 = the checkpoint's default).
        tpp_every: re-run temporal-position prediction every n anchor steps (0 = once per point).
        interpolator: 'ldh' (the local diffusion head) or a baseline: linear, cubic, min_snap.
        control_rate_hz: rate of the streamed fine targets (the paper streams at 30 Hz).
        lookahead: plan the next segment when this many targets of the current one remain.
        camera_timeout_s: no image for this long holds the arm until images return.
        step_budget_ms: a planning step slower than this is reported with a warning.
        auto_start: start an episode as soon as camera and joint states arrive.
        base_frame: frame of every Cartesian quantity.
        extra_frames: frames accepted for referring points besides base_frame.
        extra_frame_poses: for each extra frame, base_T_frame as x y z qx qy qz qw (flat list).
        workspace_min: lower corner (m) of the box referring points must lie in (base_frame).
        workspace_max: upper corner (m) of that box.
        max_reach_m: referring points farther than this from the shoulder are rejected.
        image_topic, joint_states_topic, referring_point_topic, target_pose_topic,
        gripper_topic, anchors_topic, markers_topic, status_topic: topic names.
    """

    checkpoint: str = ''
    device: str = 'cpu'
    ddim_steps: int = 0
    tpp_every: int = 0
    interpolator: str = 'ldh'
    control_rate_hz: float = 30.0
    lookahead: int = 3
    camera_timeout_s: float = 0.5
    step_budget_ms: float = 100.0
    auto_start: bool = True
    base_frame: str = robot.BASE_FRAME
    extra_frames: list = field(default_factory=lambda: ['world'])
    extra_frame_poses: list = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    workspace_min: list = field(default_factory=lambda: [-0.1, -0.45, 0.02])
    workspace_max: list = field(default_factory=lambda: [0.6, 0.45, 0.6])
    max_reach_m: float = 0.62
    image_topic: str = topics.COLOR_IMAGE
    joint_states_topic: str = topics.JOINT_STATES
    referring_point_topic: str = topics.REFERRING_POINT
    target_pose_topic: str = topics.TARGET_POSE
    gripper_topic: str = topics.GRIPPER_CMD
    anchors_topic: str = topics.ANCHORS
    markers_topic: str = topics.MARKERS
    status_topic: str = topics.POLICY_STATUS


SHOULDER = np.array([0.0, 0.0, 0.123])  # joint2 axis height above base_link (m)


@dataclass
class LiveObservation:
    """What the controller sees: latest camera frame and robot state."""

    rgb: np.ndarray
    tcp_pose: np.ndarray
    gripper_m: float


def default_checkpoint() -> str:
    """The checkpoint bundled with the package (pick_place)."""
    return str(checkpoint_path('pick_place'))


def check_workspace(point, cfg: PolicyNodeConfig) -> str:
    """'' when `point` (3,) is inside the configured workspace, else the reason it is not."""
    lo, hi = np.asarray(cfg.workspace_min), np.asarray(cfg.workspace_max)
    if np.any(point < lo) or np.any(point > hi):
        return f'point {np.round(point, 3).tolist()} outside workspace box {lo.tolist()}..{hi.tolist()}'
    reach = float(np.linalg.norm(point - SHOULDER))
    if reach > cfg.max_reach_m:
        return f'point {np.round(point, 3).tolist()} is {reach:.2f} m from the shoulder (max {cfg.max_reach_m} m)'
    return ''


def known_frames(cfg: PolicyNodeConfig) -> dict:
    """{frame: base_T_frame (4, 4)} from the extra_frames / extra_frame_poses parameters."""
    poses = np.asarray(cfg.extra_frame_poses, dtype=float).reshape(-1, 7)
    if len(poses) != len(cfg.extra_frames):
        raise ValueError(f'extra_frame_poses has {len(poses)} poses for {len(cfg.extra_frames)} extra_frames')
    frames = {cfg.base_frame: np.eye(4)}
    for name, pose in zip(cfg.extra_frames, poses):
        frames[name] = transform_matrix(pose[:3], pose[3:])
    return frames


class Planner:
    """Runs PolicyController.next_chunk on a worker thread; one request in flight at a time."""

    def __init__(self, controller):
        self.controller = controller
        self.lock = threading.Lock()
        self.requests = queue.Queue(maxsize=1)
        self.results = queue.Queue()
        self.busy = False
        self.generation = 0
        self.thread = threading.Thread(target=self._work, daemon=True)
        self.thread.start()

    def submit(self, obs) -> None:
        """Ask for the next segment planned from `obs`."""
        self.busy = True
        self.requests.put((self.generation, obs))

    def invalidate(self) -> None:
        """Results of requests submitted before now are dropped."""
        self.generation += 1

    def poll(self):
        """(chunk, segment, seconds) of a finished current-generation request, else None."""
        try:
            generation, chunk, segment, seconds, error = self.results.get_nowait()
        except queue.Empty:
            return None
        self.busy = False
        if error is not None:
            raise error
        return None if generation != self.generation else (chunk, segment, seconds)

    def _work(self):
        while True:
            generation, obs = self.requests.get()
            if obs is None:
                return
            start = time.perf_counter()
            try:
                with self.lock:
                    chunk = self.controller.next_chunk(obs)
                    segment = self.controller.last_segment
                self.results.put((generation, chunk, segment, time.perf_counter() - start, None))
            except Exception as err:  # reported by the node, never kills the thread
                self.results.put((generation, [], None, time.perf_counter() - start, err))

    def stop(self):
        """End the worker thread."""
        self.requests.put((0, None))


class PolicyNode(Node):
    """Thin adapter: topics <-> PolicyController (rev_core.RevPolicy)."""

    def __init__(self, policy=None):
        super().__init__(NAME)
        self.cfg = declare_from_dataclass(self, PolicyNodeConfig())
        self.frames = known_frames(self.cfg)
        from rev_ros.kinematics import PiperKinematics
        from rev_ros.policy_controller import PolicyController
        self.kin = PiperKinematics()
        self.controller = PolicyController(policy or self._load_policy())
        self.planner = Planner(self.controller)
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
        self.state = 'waiting_for_inputs'
        self.episode_active = False
        self.point = None
        self.k = None
        self.step_index = 0
        self.last_step_ms = 0.0
        self.warning = ''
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
        self.state = 'running'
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
            if self.cfg.auto_start and self.state == 'waiting_for_inputs' and self._inputs_ready():
                self._start_episode()
            return
        if self._camera_stale():
            if self.state != 'holding_stale_camera':
                self._warn(f'no camera image for {self.cfg.camera_timeout_s} s: holding the arm', key='stale')
            self.state = 'holding_stale_camera'
            return
        if self.state == 'holding_stale_camera':
            self.get_logger().info('camera images are back: resuming')
            self.state = 'running'
        self._collect_plan()
        if len(self.targets) <= self.cfg.lookahead and not self.planner.busy and not self.controller.done:
            self.planner.submit(self._observation())
        if self.targets:
            self._publish_target(*self.targets.pop(0))
        elif self.controller.done and not self.planner.busy:
            self.episode_active = False
            self.state = 'done'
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
        level = 'warn' if self.warning else 'ok'
        values = {
            'state': self.state, 'episode_step': self.step_index, 'last_step_ms': round(self.last_step_ms, 1),
            'referring_point': '' if self.point is None else np.round(self.point, 4).tolist(),
            'k': '' if self.k is None else self.k, 'queued_targets': len(self.targets),
            'checkpoint': self.checkpoint,
        }
        self.status_pub.publish(make_status(NAME, level, self.warning or self.state, values))
        self.warning = ''

    def _warn(self, text: str, key: str = 'input'):
        self.warning = text
        self.get_logger().warning(text, throttle_duration_sec=1.0)
        self._publish_status()
        self.warning = text  # keep it for the next periodic status too

    def destroy_node(self):
        """Stop the planner thread, then destroy the node."""
        self.planner.stop()
        return super().destroy_node()


def main(args=None):
    """Entry point of `ros2 run rev_ros policy_node` (exit code 1 when the checkpoint is unusable)."""
    return run_node(NAME, __doc__, PolicyNodeConfig(), PolicyNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
