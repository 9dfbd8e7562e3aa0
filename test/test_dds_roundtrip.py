"""Two processes over real DDS: a child publishes a PointStamped and an rgb8 Image; we check both."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import Image

from rev_msgs_py import qos, topics
from rev_msgs_py.geometry import point_stamped_to_referring_point
from rev_msgs_py.image import image_to_numpy

pytestmark = pytest.mark.ros

TALKER = Path(__file__).parent / 'helpers' / 'dds_talker.py'
TIMEOUT_S = 20.0
SIZE = 128


def expected_pattern():
    """The talker's image, rebuilt here: R = row, G = column, B = (7 row + 3 column) mod 256."""
    image = np.zeros((SIZE, SIZE, 3), np.uint8)
    for r in range(SIZE):
        for c in range(SIZE):
            image[r, c] = (r, c, (7 * r + 3 * c) % 256)
    return image


@pytest.fixture
def talker():
    namespace = f'/dds_test_{os.getpid()}'
    proc = subprocess.Popen([sys.executable, str(TALKER), namespace, str(TIMEOUT_S + 10)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        yield namespace, proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)


def receive(namespace, proc):
    """Spin a listener until one point and one image arrived; returns (point msg, image msg)."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node('dds_listener', context=context)
    executor = SingleThreadedExecutor(context=context)
    got = {}
    try:
        node.create_subscription(PointStamped, f'{namespace}/{topics.REFERRING_POINT}',
                                 lambda m: got.setdefault('point', m), qos.COMMANDS)
        node.create_subscription(Image, f'{namespace}/{topics.COLOR_IMAGE}',
                                 lambda m: got.setdefault('image', m), qos.SENSOR_DATA)
        executor.add_node(node)
        deadline = time.monotonic() + TIMEOUT_S
        while len(got) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, f'talker died: {proc.stdout.read().decode(errors="replace")}'
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert set(got) == {'point', 'image'}, f'received only {sorted(got)} within {TIMEOUT_S} s'
    return got['point'], got['image']


def test_point_and_image_arrive_intact(talker):
    namespace, proc = talker
    point_msg, image_msg = receive(namespace, proc)

    assert point_msg.header.frame_id == topics.BASE_FRAME
    np.testing.assert_array_equal(point_stamped_to_referring_point(point_msg), [0.31, -0.12, 0.205])

    assert (image_msg.height, image_msg.width, image_msg.encoding) == (SIZE, SIZE, 'rgb8')
    assert image_msg.header.frame_id == topics.CAMERA_OPTICAL_FRAME
    expected = expected_pattern()
    assert bytes(image_msg.data) == expected.tobytes()
    np.testing.assert_array_equal(image_to_numpy(image_msg), expected)
