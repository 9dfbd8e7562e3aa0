"""image_click_to_point: a click in the camera image becomes a referring point.

rqt_image_view publishes a left click on an image topic T as geometry_msgs/Point on
`T_mouse_left` (x = column, y = row, in pixels of the image). This node looks the depth up
around that pixel, deprojects it through the camera's intrinsics (camera_info) and pose, and
publishes the 3D point on referring_point (PointStamped in base_link):

    (u, v) --depth window (median of the valid depths in (2 w + 1)^2 px)--> d
    p_cam  = d * K^-1 [u, v, 1]          optical frame: x right, y down, z forward (m)
    p_base = base_T_camera * p_cam       camera_pose parameter, default: config/sim.yaml's camera

No valid depth in the window (a hole, the sky, NaN, a 16UC1 zero) gives a clear warning and no
point. Any resolution works: the depth image (32FC1 m or 16UC1 mm, registered to the clicked image,
e.g. a RealSense's aligned_depth_to_color/image_raw) must have camera_info's size. rqt_image_view
names the click topic after the base image topic, so a compressed view clicks on the same topic.
To steer by clicking: `ros2 run rqt_image_view rqt_image_view /camera/color/image_raw` (tick
the "mouse click" box) next to `ros2 run rev_ros image_click_to_point`.
"""
from dataclasses import dataclass, field, fields

import numpy as np
from geometry_msgs.msg import Point, PointStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image

from rev_msgs_py import qos, topics
from rev_msgs_py.camera_info import camera_info_to_intrinsics
from rev_msgs_py.errors import MessageError
from rev_msgs_py.geometry import make_point_stamped, transform_matrix
from rev_msgs_py.image import depth_to_metres, image_to_numpy
from rev_msgs_py.params import declare_from_dataclass
from rev_ros.nodes.runner import run_node

NAME = 'image_click_to_point'


@dataclass
class ImageClickConfig:
    """ROS parameters of image_click_to_point, all read at start-up.

    Args:
        image_topic: the image the user clicks on; rqt_image_view sends its clicks on
            `<image_topic>_mouse_left`.
        click_topic: click input (geometry_msgs/Point, x = column, y = row, px); '' = image_topic +
            '_mouse_left'.
        depth_topic: depth image registered to the clicked image (sensor_msgs/Image, 32FC1 m or 16UC1 mm).
        camera_info_topic: intrinsics of the clicked image (sensor_msgs/CameraInfo).
        output_topic: referring point output (geometry_msgs/PointStamped in base_frame).
        base_frame: frame of the published points.
        camera_pose: base_T_camera of the optical frame as x y z (m) qx qy qz qw; [] = the simulated
            camera of config/sim.yaml.
        window_px: half size of the depth window around the click, px (>= 0; 1 = a 3x3 px window).
        max_depth_m: depths beyond this (or <= 0, NaN) are not valid readings, m.
    """

    image_topic: str = topics.COLOR_IMAGE
    click_topic: str = ''
    depth_topic: str = topics.DEPTH_IMAGE
    camera_info_topic: str = topics.COLOR_CAMERA_INFO
    output_topic: str = topics.REFERRING_POINT
    base_frame: str = topics.BASE_FRAME
    camera_pose: list = field(default_factory=list)
    window_px: int = 1
    max_depth_m: float = 5.0


READ_ONLY = tuple(f.name for f in fields(ImageClickConfig))  # read once at start-up: a change needs a restart


def sim_camera_pose() -> np.ndarray:
    """base_T_camera (4, 4) of the simulated camera in config/sim.yaml (optical frame)."""
    from sim_bridge.sim_config import load_sim_config
    cam = load_sim_config().camera
    forward = np.subtract(cam.target, cam.eye)
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, cam.up)
    right = right / np.linalg.norm(right)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([right, np.cross(forward, right), forward])
    T[:3, 3] = cam.eye
    return T


def window_depth(depth: np.ndarray, u: int, v: int, half: int, max_depth_m: float) -> float | None:
    """Median of the valid depths (m) in the (2 half + 1)^2 window at column u, row v, or None."""
    h, w = depth.shape
    patch = depth[max(v - half, 0):min(v + half + 1, h), max(u - half, 0):min(u + half + 1, w)]
    valid = patch[np.isfinite(patch) & (patch > 0) & (patch <= max_depth_m)]
    return float(np.median(valid)) if valid.size else None


def deproject(u: float, v: float, depth_m: float, K: np.ndarray, base_T_camera: np.ndarray) -> np.ndarray:
    """Pixel (u column, v row) at depth (m, along the optical axis) -> (3,) point in base."""
    p_cam = np.array([(u - K[0, 2]) / K[0, 0] * depth_m, (v - K[1, 2]) / K[1, 1] * depth_m, depth_m])
    return base_T_camera[:3, :3] @ p_cam + base_T_camera[:3, 3]


class ImageClickToPoint(Node):
    """Clicks (pixel) + depth + camera_info + camera pose -> referring points."""

    def __init__(self):
        super().__init__(NAME)
        self.cfg = declare_from_dataclass(self, ImageClickConfig(), read_only=READ_ONLY)
        pose = np.asarray(self.cfg.camera_pose, dtype=float)
        if pose.size not in (0, 7):
            raise ValueError(f'camera_pose needs 7 values (x y z qx qy qz qw), got {pose.size}')
        self.base_T_camera = sim_camera_pose() if pose.size == 0 else transform_matrix(pose[:3], pose[3:])
        self.depth = None
        self.K, self.info_size = None, None
        click_topic = self.cfg.click_topic or f'{self.cfg.image_topic}_mouse_left'
        self.pub = self.create_publisher(PointStamped, self.cfg.output_topic, qos.COMMANDS)
        self.create_subscription(Point, click_topic, self._on_click, qos.COMMANDS)
        self.create_subscription(Image, self.cfg.depth_topic, self._on_depth, qos.SENSOR_DATA)
        self.create_subscription(CameraInfo, self.cfg.camera_info_topic, self._on_info, qos.SENSOR_DATA)
        self.get_logger().info(f'clicks on {self.resolve_topic_name(click_topic)} -> '
                               f'{self.resolve_topic_name(self.cfg.output_topic)}')

    def _on_depth(self, msg: Image):
        try:
            self.depth = depth_to_metres(image_to_numpy(msg), msg.encoding)
        except MessageError as err:
            self.get_logger().warning(f'depth image rejected: {err}', throttle_duration_sec=5.0)

    def _on_info(self, msg: CameraInfo):
        try:
            self.K, width, height, _ = camera_info_to_intrinsics(msg)
            self.info_size = (height, width)
        except MessageError as err:
            self.get_logger().warning(f'camera_info rejected: {err}', throttle_duration_sec=5.0)

    def _on_click(self, msg: Point):
        if self.depth is None or self.K is None:
            self.get_logger().warning('click ignored: no depth image or camera_info yet')
            return
        if not (np.isfinite(msg.x) and np.isfinite(msg.y)):
            self.get_logger().warning('click ignored: pixel coordinates not finite')
            return
        u, v = int(round(msg.x)), int(round(msg.y))
        h, w = self.depth.shape
        if self.depth.shape != self.info_size:
            self.get_logger().warning(f'click ignored: the {w}x{h} depth image does not match camera_info '
                                      f'({self.info_size[1]}x{self.info_size[0]}); use depth registered to the image')
            return
        if not (0 <= u < w and 0 <= v < h):
            self.get_logger().warning(f'click ignored: pixel ({u}, {v}) outside the {w}x{h} depth image')
            return
        d = window_depth(self.depth, u, v, max(0, self.cfg.window_px), self.cfg.max_depth_m)
        if d is None:
            self.get_logger().warning(f'click at ({u}, {v}) ignored: no valid depth within {self.cfg.window_px} px')
            return
        point = deproject(u, v, d, self.K, self.base_T_camera)
        self.pub.publish(make_point_stamped(point, self.cfg.base_frame, self.get_clock().now().to_msg()))
        self.get_logger().info(f'click ({u}, {v}) at {d:.3f} m -> referring point {np.round(point, 3).tolist()}')


def main(args=None):
    """Entry point of `ros2 run rev_ros image_click_to_point`."""
    return run_node(NAME, __doc__, ImageClickConfig(), ImageClickToPoint, args)


if __name__ == '__main__':
    raise SystemExit(main())
