"""policy_node's colour stream (rev_ros.nodes.color_input) over real DDS: raw frames of any
size and CompressedImage frames on `<topic>/compressed` become RGB; bad frames are warnings."""

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.node import Node  # noqa: E402
from helpers.spin import spin_nodes_until  # noqa: E402
from sensor_msgs.msg import CompressedImage, Image  # noqa: E402

from rev_msgs_py import qos, topics  # noqa: E402
from rev_msgs_py.image import numpy_to_image, rgb_to_compressed  # noqa: E402
from rev_ros.nodes.color_input import ColorInput, transport_topic  # noqa: E402

pytestmark = pytest.mark.ros
RGB = np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)


class Listener(Node):
    def __init__(self, transport, size=(0, 0)):
        super().__init__('color_listener')
        self.warnings, self.size = [], size
        self.color = ColorInput(self, topics.COLOR_IMAGE, transport, lambda: self.size)

    def _warn(self, text, key):
        self.warnings.append((key, text))




def _publisher(msg_type, topic, make):
    node = rclpy.create_node('color_pub')
    pub = node.create_publisher(msg_type, topic, qos.SENSOR_DATA)
    node.create_timer(0.05, lambda: pub.publish(make()))
    return node


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def test_raw_frames_of_any_size_are_kept_as_rgb(ros):
    listener = Listener('raw')
    pub = _publisher(Image, topics.COLOR_IMAGE, lambda: numpy_to_image(RGB[..., ::-1], 'bgr8', 'cam'))
    assert spin_nodes_until([listener, pub], lambda: listener.color.rgb is not None)
    np.testing.assert_array_equal(listener.color.rgb, RGB)
    assert listener.color.last_time is not None and not listener.warnings
    listener.size = (128, 128)  # camera_width / camera_height other than 0: only that size
    listener.color.rgb = None
    assert spin_nodes_until([listener, pub], lambda: any(k == 'image_size' for k, _ in listener.warnings))
    assert listener.color.rgb is None and 'expected 128x128' in listener.warnings[-1][1]
    listener.destroy_node()
    pub.destroy_node()


def test_compressed_frames_on_the_transport_topic_and_bad_ones_warn(ros):
    listener = Listener('compressed')
    assert listener.color.topic == f'{topics.COLOR_IMAGE}/compressed'
    pub = _publisher(CompressedImage, listener.color.topic, lambda: rgb_to_compressed(RGB, 'png', 'cam'))
    assert spin_nodes_until([listener, pub], lambda: listener.color.rgb is not None)
    np.testing.assert_array_equal(listener.color.rgb, RGB)
    pub.destroy_node()
    garbage = CompressedImage(format='rgb8; jpeg compressed bgr8', data=b'\xff\xd8 not a jpeg')
    pub = _publisher(CompressedImage, listener.color.topic, lambda: garbage)
    assert spin_nodes_until([listener, pub], lambda: any('could not be decoded' in t for _, t in listener.warnings))
    listener.destroy_node()
    pub.destroy_node()


def test_transport_names():
    assert transport_topic('camera/color/image_raw', 'raw') == 'camera/color/image_raw'
    assert transport_topic('camera/color/image_raw/', 'compressed') == 'camera/color/image_raw/compressed'
    with pytest.raises(ValueError, match='image_transport'):
        ColorInput(None, 'x', 'theora', lambda: (0, 0))
