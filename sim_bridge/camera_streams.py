"""The sim camera on the topics a RealSense (realsense2_camera + image_transport) uses.

Colour goes out as sensor_msgs/Image rgb8 on color_topic and, with `color_compression` jpeg or
png, also as sensor_msgs/CompressedImage on `<color_topic>/compressed` (format
"rgb8; jpeg compressed bgr8", as compressed_image_transport writes it). Depth is 32FC1 m or,
with `depth_encoding: 16UC1`, mm with 0 = no reading (aligned_depth_to_color's encoding).
camera_info has the rendered size. Each stream is encoded only while someone subscribes it.
"""
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from rev_msgs_py import qos
from rev_msgs_py.camera_info import intrinsics_to_camera_info
from rev_msgs_py.image import metres_to_millimetres, numpy_to_image, rgb_to_compressed


def _wanted(publisher) -> bool:
    return publisher is not None and publisher.get_subscription_count() > 0


class CameraStreams:
    """Publishers of the colour, compressed colour, depth and camera_info streams.

    Args:
        node: the rclpy Node that owns them.
        config: callable returning the node's SimBridgeConfig (topics, color_compression,
            depth_encoding, and the live publish_depth).
    """

    def __init__(self, node, config):
        self.config = config
        cfg = config()
        self.color = node.create_publisher(Image, cfg.color_topic, qos.SENSOR_DATA)
        self.compressed = (node.create_publisher(CompressedImage, f'{cfg.color_topic.rstrip("/")}/compressed',
                                                 qos.SENSOR_DATA) if cfg.color_compression else None)
        self.depth = node.create_publisher(Image, cfg.depth_topic, qos.SENSOR_DATA)
        self.info = node.create_publisher(CameraInfo, cfg.camera_info_topic, qos.SENSOR_DATA)

    def wanted(self) -> bool:
        """True when some stream has a subscriber (else nothing needs rendering)."""
        return any(_wanted(p) for p in (self.color, self.compressed, self.info)) or self._depth_wanted()

    def _depth_wanted(self) -> bool:
        return self.config().publish_depth and _wanted(self.depth)

    def publish(self, rgb, depth, camera, frame: str, stamp) -> None:
        """Publish one rendered frame: rgb (H, W, 3) uint8, depth (H, W) m, camera (k, width, height)."""
        if _wanted(self.color):
            self.color.publish(numpy_to_image(rgb, 'rgb8', frame, stamp))
        if _wanted(self.compressed):
            self.compressed.publish(rgb_to_compressed(rgb, self.config().color_compression, frame, stamp))
        if self._depth_wanted():
            if self.config().depth_encoding == '16UC1':
                self.depth.publish(numpy_to_image(metres_to_millimetres(depth), '16UC1', frame, stamp))
            else:
                self.depth.publish(numpy_to_image(depth, '32FC1', frame, stamp))
        self.info.publish(intrinsics_to_camera_info(camera.k, camera.width, camera.height, frame, stamp))
