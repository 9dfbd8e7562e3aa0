"""Colour stream of policy_node: the latest camera frame as (H, W, 3) uint8 RGB.

`image_transport: raw` subscribes sensor_msgs/Image (rgb8, bgr8, mono8) on the image topic;
`compressed` subscribes sensor_msgs/CompressedImage (jpeg / png) on `<image topic>/compressed`,
as image_transport names it. Frames of any size are kept as they come: the policy fits them to
its model input (rev_core.frame_fit), as training does. A bad frame is a throttled warning
through the node's `_warn(text, key)`, never an exception.
"""
import time

from sensor_msgs.msg import CompressedImage, Image

from rev_msgs_py import qos
from rev_msgs_py.errors import MessageError
from rev_msgs_py.image import compressed_to_rgb, to_rgb

TRANSPORTS = ('raw', 'compressed')


def transport_topic(topic: str, transport: str) -> str:
    """The topic that carries `topic` over `transport` (image_transport's naming)."""
    return topic if transport == 'raw' else f'{topic.rstrip("/")}/{transport}'


class ColorInput:
    """Latest colour frame of a node.

    Args:
        node: the rclpy Node that owns the subscription (its `_warn(text, key)` reports).
        topic: base image topic (e.g. camera/color/image_raw).
        transport: 'raw' or 'compressed'.
        size: callable returning the required (width, height), px; a 0 in either = any size.
    """

    def __init__(self, node, topic: str, transport: str, size):
        if transport not in TRANSPORTS:
            raise ValueError(f'image_transport must be one of {list(TRANSPORTS)}, got {transport!r}')
        self.node, self.size = node, size
        self.rgb, self.last_time = None, None
        self.topic = transport_topic(topic, transport)
        if transport == 'raw':
            node.create_subscription(Image, self.topic, self._on_image, qos.SENSOR_DATA)
        else:
            node.create_subscription(CompressedImage, self.topic, self._on_compressed, qos.SENSOR_DATA)

    def _on_image(self, msg: Image) -> None:
        try:
            rgb = to_rgb(msg)
        except MessageError as err:
            self.node._warn(f'camera image rejected: {err}', key='image')
            return
        self._keep(rgb)

    def _on_compressed(self, msg: CompressedImage) -> None:
        try:
            rgb = compressed_to_rgb(msg.format, msg.data)
        except MessageError as err:
            self.node._warn(f'compressed camera image rejected: {err}', key='image')
            return
        self._keep(rgb)

    def _keep(self, rgb) -> None:
        width, height = self.size()
        if width and height and rgb.shape[:2] != (height, width):
            self.node._warn(f'camera image rejected: {rgb.shape[1]}x{rgb.shape[0]} px, expected {width}x{height} '
                            '(camera_width, camera_height; 0 = any size)', key='image_size')
            return
        self.rgb, self.last_time = rgb, time.monotonic()
