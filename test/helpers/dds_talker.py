"""Child process for test/test_dds_roundtrip.py: publishes a referring point and a patterned image.

Usage: python dds_talker.py NAMESPACE [LIFETIME_S]

Publishes on NAMESPACE + rev_msgs_py.topics.REFERRING_POINT (PointStamped, COMMANDS QoS) and
NAMESPACE + COLOR_IMAGE (128x128 rgb8 Image, SENSOR_DATA QoS) at 20 Hz until interrupted or
LIFETIME_S (default 30 s) has passed, so it can never outlive a crashed test for long.
"""
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from rev_msgs_py import qos, topics
from rev_msgs_py.geometry import make_point_stamped
from rev_msgs_py.image import numpy_to_image

POINT = (0.31, -0.12, 0.205)
SIZE = 128


def pattern(size: int = SIZE) -> np.ndarray:
    """(size, size, 3) uint8: R = row, G = column, B = (7 row + 3 column) mod 256."""
    rows, cols = np.mgrid[0:size, 0:size]
    return np.stack([rows, cols, (7 * rows + 3 * cols) % 256], axis=-1).astype(np.uint8)


class Talker(Node):
    """Publishes the point and the image on a timer."""

    def __init__(self, namespace: str):
        super().__init__('dds_talker')
        self.point_pub = self.create_publisher(
            type(make_point_stamped(POINT)), f'{namespace}/{topics.REFERRING_POINT}', qos.COMMANDS)
        self.image = numpy_to_image(pattern(), 'rgb8', frame_id=topics.CAMERA_OPTICAL_FRAME)
        self.image_pub = self.create_publisher(type(self.image), f'{namespace}/{topics.COLOR_IMAGE}', qos.SENSOR_DATA)
        self.create_timer(0.05, self.publish)

    def publish(self):
        stamp = self.get_clock().now().to_msg()
        self.point_pub.publish(make_point_stamped(POINT, topics.BASE_FRAME, stamp))
        self.image.header.stamp = stamp
        self.image_pub.publish(self.image)


def main():
    namespace = sys.argv[1]
    lifetime = float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
    rclpy.init()
    node = Talker(namespace)
    deadline = time.monotonic() + lifetime
    try:
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
