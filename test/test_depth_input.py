"""policy_node's depth stream (rev_ros.nodes.depth_input) over real DDS: depth + camera_info in,
a CameraModel with the configured extrinsics out; stale or unknown-frame streams hold."""
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.node import Node  # noqa: E402
from helpers.spin import spin_nodes_until  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image  # noqa: E402

from rev_msgs_py import qos, topics  # noqa: E402
from rev_msgs_py.camera_info import intrinsics_to_camera_info  # noqa: E402
from rev_msgs_py.image import numpy_to_image  # noqa: E402
from rev_ros.nodes.depth_input import HOLD_STATE, DepthInput  # noqa: E402

FRAME = 'camera_color_optical_frame'
K = np.array([[100.0, 0, 15.5], [0, 100.0, 11.5], [0, 0, 1]])


class Listener(Node):
    def __init__(self, frames, timeout):
        super().__init__('depth_listener')
        self.warnings = []
        self.frames, self.timeout = frames, timeout
        self.depth_input = DepthInput(self, lambda: self.frames, lambda: self.timeout)

    def _warn(self, text, key):
        self.warnings.append((key, text))




def _publish(pub_node, depth, encoding_ok=True):
    info = pub_node.create_publisher(CameraInfo, topics.COLOR_CAMERA_INFO, qos.SENSOR_DATA)
    img = pub_node.create_publisher(Image, topics.DEPTH_IMAGE, qos.SENSOR_DATA)

    def tick():
        info.publish(intrinsics_to_camera_info(K, 32, 24, FRAME))
        img.publish(numpy_to_image(depth, '32FC1', FRAME) if encoding_ok
                    else numpy_to_image(np.zeros((24, 32), np.uint8), 'mono8', FRAME))
    return pub_node.create_timer(0.05, tick)


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def test_depth_and_camera_reach_the_observation(ros):
    pose = np.eye(4)
    pose[:3, 3] = [0.6, 0.0, 0.85]
    listener = Listener({'base_link': np.eye(4), FRAME: pose}, 5.0)
    pub = rclpy.create_node('depth_pub')
    depth = np.full((24, 32), 0.8, np.float32)
    _publish(pub, depth)
    assert listener.depth_input.hold_reason()[0] == HOLD_STATE  # nothing yet: hold
    assert spin_nodes_until([listener, pub], lambda: listener.depth_input.depth is not None)
    d = listener.depth_input
    np.testing.assert_array_equal(d.depth, depth)
    np.testing.assert_allclose(d.camera.k, K)
    np.testing.assert_allclose(d.camera.base_T_camera, pose)
    assert d.hold_reason() == ('', '')
    listener.timeout = 0.0  # every frame is now too old: the stream counts as stale
    time.sleep(0.01)
    state, text = d.hold_reason()
    assert state == HOLD_STATE and 'no depth image' in text
    listener.destroy_node()
    pub.destroy_node()


def test_unknown_camera_frame_and_wrong_encoding_hold_with_a_reason(ros):
    listener = Listener({'base_link': np.eye(4)}, 5.0)
    pub = rclpy.create_node('depth_pub')
    _publish(pub, np.ones((24, 32), np.float32))
    assert spin_nodes_until([listener, pub], lambda: listener.depth_input.k is not None)
    spin_nodes_until([listener, pub], lambda: False, limit_s=0.3)
    state, text = listener.depth_input.hold_reason()
    assert state == HOLD_STATE and FRAME in text and 'extra_frames' in text
    assert listener.depth_input.depth is None
    pub.destroy_node()
    pub = rclpy.create_node('depth_pub_mono')
    _publish(pub, None, encoding_ok=False)
    assert spin_nodes_until([listener, pub], lambda: any(k == 'depth' for k, _ in listener.warnings))
    listener.destroy_node()
    pub.destroy_node()


def test_millimetre_depth_at_any_size_with_its_camera_info(ros):
    """16UC1 mm (a RealSense's aligned depth, 0 = no reading) at 64x48 becomes metres with NaN
    holes; a depth image of another size than camera_info is refused with a warning."""
    pose = np.eye(4)
    listener = Listener({'base_link': np.eye(4), FRAME: pose}, 5.0)
    pub = rclpy.create_node('depth_pub_mm')
    info = pub.create_publisher(CameraInfo, topics.COLOR_CAMERA_INFO, qos.SENSOR_DATA)
    img = pub.create_publisher(Image, topics.DEPTH_IMAGE, qos.SENSOR_DATA)
    mm = np.full((48, 64), 800, np.uint16)
    mm[0, :5] = 0
    k = np.array([[200.0, 0, 31.5], [0, 200.0, 23.5], [0, 0, 1]])
    size = {'w': 64, 'h': 48}

    def tick():
        info.publish(intrinsics_to_camera_info(k, size['w'], size['h'], FRAME))
        img.publish(numpy_to_image(mm, '16UC1', FRAME))
    pub.create_timer(0.05, tick)
    assert spin_nodes_until([listener, pub], lambda: listener.depth_input.depth is not None)
    d = listener.depth_input
    assert d.depth.dtype == np.float32 and np.isnan(d.depth[0, :5]).all()
    np.testing.assert_allclose(d.depth[1:], 0.8)
    assert (d.camera.width, d.camera.height) == (64, 48)
    size['w'], size['h'] = 32, 24  # camera_info of another camera
    assert spin_nodes_until([listener, pub], lambda: any('camera_info is 32x24' in t for _, t in listener.warnings))
    listener.destroy_node()
    pub.destroy_node()
