"""DemoObserver: the demo's own node. It plays the planner (publishes the referring point),
drives the services, and records what the user should see (camera, tcp path, plan, status)."""
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, Pose
from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import Image
from std_srvs.srv import Trigger

from rev_msgs_py import qos, topics
from rev_msgs_py.geometry import make_point_stamped
from rev_msgs_py.image import to_rgb
from rev_msgs_py.status import status_values
from rev_ros.nodes.services import call_trigger


class DemoObserver(Node):
    """Records camera frames (unless `keep_frames` is False: `rev eval --ros` needs none), tcp
    positions, anchor plans and statuses; publishes the point."""

    def __init__(self, namespace: str = '', keep_frames: bool = True):
        super().__init__('rev_demo', namespace=namespace)
        self.keep_frames = keep_frames
        self.frames = []          # (time_s, rgb, tcp_trace_len, anchors, k)
        self.tcp = []             # (time_s, xyz)
        self.anchors = None
        self.policy_status = {}
        self.ik_status = {}
        self.task_status = {}
        self.recording = False
        self.create_subscription(Image, topics.COLOR_IMAGE, self._on_image, qos.SENSOR_DATA)
        self.create_subscription(Pose, topics.END_POSE, self._on_end_pose, qos.STATE)
        self.create_subscription(Path, topics.ANCHORS, self._on_anchors, qos.LATCHED)
        self.create_subscription(DiagnosticStatus, topics.POLICY_STATUS, self._on_policy_status, qos.LATCHED)
        self.create_subscription(DiagnosticStatus, topics.IK_STATUS, self._on_ik_status, qos.LATCHED)
        self.create_subscription(DiagnosticStatus, topics.TASK_STATUS, self._on_task_status, qos.LATCHED)
        self.point_pub = self.create_publisher(PointStamped, topics.REFERRING_POINT, qos.COMMANDS)
        self.sim_reset = self.create_client(Trigger, topics.SIM_RESET)
        self.policy_reset = self.create_client(Trigger, topics.POLICY_RESET)
        self.latest_rgb = None

    def _now(self) -> float:
        return time.monotonic()

    def _on_image(self, msg):
        self.latest_rgb = to_rgb(msg)
        if self.recording and self.keep_frames:
            k = self.policy_status.get('k', '')
            self.frames.append((self._now(), self.latest_rgb, len(self.tcp), self.anchors,
                                int(k) if k not in ('', None) else None))

    def _on_end_pose(self, msg):
        if self.recording:
            self.tcp.append((self._now(), np.array([msg.position.x, msg.position.y, msg.position.z])))

    def _on_anchors(self, msg):
        self.anchors = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses])

    def _on_policy_status(self, msg):
        self.policy_status = status_values(msg)

    def _on_ik_status(self, msg):
        self.ik_status = status_values(msg)

    def _on_task_status(self, msg):
        self.task_status = status_values(msg)

    def inputs_ready(self) -> bool:
        """True once every node has been heard from."""
        return self.latest_rgb is not None and bool(self.policy_status) and bool(self.task_status)

    def call(self, client, executor, timeout_s: float = 10.0):
        """Call a std_srvs/Trigger service; returns the response or raises TimeoutError."""
        return call_trigger(client, executor, timeout_s)

    def publish_point(self, point) -> None:
        """Publish the referring point in base_link."""
        self.point_pub.publish(make_point_stamped(point, topics.BASE_FRAME, self.get_clock().now().to_msg()))

    def tcp_path(self) -> np.ndarray:
        """(T, 3) recorded tcp positions."""
        return np.array([p for _, p in self.tcp]) if self.tcp else np.zeros((0, 3))
