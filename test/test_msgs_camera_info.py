"""CameraInfo <-> intrinsics."""
import numpy as np
import pytest
from sensor_msgs.msg import CameraInfo

from rev_msgs_py.camera_info import camera_info_to_intrinsics, intrinsics_to_camera_info
from rev_msgs_py.errors import MessageError, NonFiniteError

K = np.array([[110.0, 0.0, 63.5], [0.0, 111.0, 64.5], [0.0, 0.0, 1.0]])


def test_roundtrip_and_ideal_pinhole_fields():
    msg = intrinsics_to_camera_info(K, 128, 96, 'camera_color_optical_frame', stamp=1.0)
    assert msg.distortion_model == 'plumb_bob'
    np.testing.assert_array_equal(np.reshape(msg.r, (3, 3)), np.eye(3))
    P = np.reshape(msg.p, (3, 4))
    np.testing.assert_array_equal(P[:, :3], K)
    np.testing.assert_array_equal(P[:, 3], 0.0)
    K2, width, height, dist = camera_info_to_intrinsics(msg)
    np.testing.assert_array_equal(K2, K)
    assert (width, height) == (128, 96)
    np.testing.assert_array_equal(dist, np.zeros(5))
    assert msg.header.frame_id == 'camera_color_optical_frame'


def test_uncalibrated_camera_is_rejected():
    with pytest.raises(MessageError, match='fx=0.0'):
        camera_info_to_intrinsics(CameraInfo(width=10, height=10))


def test_non_finite_k_is_rejected():
    msg = intrinsics_to_camera_info(K, 128, 96, 'cam')
    k = list(msg.k)
    k[2] = float('nan')
    msg.k = k
    with pytest.raises(NonFiniteError, match='camera_info.k'):
        camera_info_to_intrinsics(msg)


def test_zero_size_is_rejected():
    msg = intrinsics_to_camera_info(K, 0, 96, 'cam')
    with pytest.raises(MessageError, match='width=0'):
        camera_info_to_intrinsics(msg)


def test_bad_k_shape_is_rejected():
    with pytest.raises(MessageError, match=r'\(3, 3\)'):
        intrinsics_to_camera_info(np.eye(4), 10, 10, 'cam')
