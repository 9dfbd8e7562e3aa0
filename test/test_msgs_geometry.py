"""Referring points and poses: validation, frame transforms, quaternion handling."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import Pose, PoseStamped

from rev_msgs_py.errors import FrameError, MessageError, NonFiniteError
from rev_msgs_py.geometry import (
    frames_from_poses, make_point_stamped, point_stamped_to_referring_point, pose7_to_pose_stamped, pose_msg_to_pose,
    pose_stamped_to_pose, pose_stamped_to_pose7, pose_to_pose_msg, pose_to_pose_stamped,
    quaternion_to_matrix, transform_matrix)


def rot_z(angle):
    """Rotation (3, 3) about z written out by hand."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_point_in_base_link_passes_through():
    msg = make_point_stamped([0.3, -0.1, 0.2], 'base_link')
    np.testing.assert_array_equal(point_stamped_to_referring_point(msg), [0.3, -0.1, 0.2])


def test_point_in_configured_frame_is_transformed():
    base_T_cam = np.eye(4)
    base_T_cam[:3, :3] = rot_z(math.pi / 2)
    base_T_cam[:3, 3] = [0.5, 0.0, 0.4]
    msg = make_point_stamped([0.1, 0.2, 0.3], 'camera_color_optical_frame')
    p = point_stamped_to_referring_point(msg, {'camera_color_optical_frame': base_T_cam})
    # rot_z(90 deg) maps (0.1, 0.2, 0.3) to (-0.2, 0.1, 0.3); then translate
    np.testing.assert_allclose(p, [0.3, 0.1, 0.7], atol=1e-12)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_point_is_rejected(bad):
    msg = make_point_stamped([0.1, 0.2, 0.3])
    msg.point.y = bad
    with pytest.raises(NonFiniteError, match='point'):
        point_stamped_to_referring_point(msg)


def test_empty_frame_is_rejected():
    with pytest.raises(FrameError, match='empty'):
        point_stamped_to_referring_point(make_point_stamped([0, 0, 0], ''))


def test_unknown_frame_is_rejected_and_named():
    with pytest.raises(FrameError, match="'world'"):
        point_stamped_to_referring_point(make_point_stamped([0, 0, 0], 'world'), {'cam': np.eye(4)})


def test_bad_configured_transform_is_a_frame_error():
    with pytest.raises(FrameError, match='4x4'):
        point_stamped_to_referring_point(make_point_stamped([0, 0, 0], 'cam'), {'cam': np.eye(3)})


def test_old_stamp_is_not_rejected():
    msg = make_point_stamped([0.2, 0.0, 0.1], stamp=0.0)
    np.testing.assert_array_equal(point_stamped_to_referring_point(msg), [0.2, 0.0, 0.1])


def test_pose_roundtrip_renormalises_and_fixes_sign():
    msg = pose_to_pose_stamped([0.1, 0.2, 0.3], [0.0, 0.0, 0.0, 1.0], 'base_link', stamp=1.0)
    msg.pose.orientation.x, msg.pose.orientation.w = 0.0, -2.0  # not unit, w < 0
    position, quat = pose_stamped_to_pose(msg, expected_frame='base_link')
    np.testing.assert_array_equal(position, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(quat, [0.0, 0.0, 0.0, 1.0])


def test_pose7_roundtrip():
    half = math.sqrt(0.5)
    pose7 = np.array([0.3, -0.2, 0.25, 0.0, half, 0.0, half])
    np.testing.assert_allclose(pose_stamped_to_pose7(pose7_to_pose_stamped(pose7)), pose7, atol=1e-15)


def test_zero_quaternion_is_rejected():
    msg = PoseStamped()
    msg.header.frame_id = 'base_link'
    msg.pose.orientation.w = 0.0  # the message default is the identity (w = 1)
    with pytest.raises(MessageError, match='norm'):
        pose_stamped_to_pose(msg)


def test_non_finite_pose_is_rejected():
    msg = pose_to_pose_stamped([0, 0, 0], [0, 0, 0, 1])
    msg.pose.position.z = math.nan
    with pytest.raises(NonFiniteError, match='position'):
        pose_stamped_to_pose(msg)
    msg = pose_to_pose_stamped([0, 0, 0], [0, 0, 0, 1])
    msg.pose.orientation.x = math.inf
    with pytest.raises(NonFiniteError, match='orientation'):
        pose_stamped_to_pose(msg)


def test_wrong_frame_is_rejected():
    with pytest.raises(FrameError, match="'tcp'"):
        pose_stamped_to_pose(pose_to_pose_stamped([0, 0, 0], [0, 0, 0, 1], 'tcp'), expected_frame='base_link')


def test_headerless_pose_helpers():
    msg = pose_to_pose_msg([1.0, 2.0, 3.0], [0.0, 0.0, 2.0, 0.0])
    assert isinstance(msg, Pose) and msg.orientation.z == 1.0
    position, quat = pose_msg_to_pose(msg)
    np.testing.assert_array_equal(position, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(quat, [0.0, 0.0, 1.0, 0.0])


def test_quaternion_matrix_matches_hand_rotation():
    angle = 0.7
    quat = [0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2)]
    np.testing.assert_allclose(quaternion_to_matrix(quat), rot_z(angle), atol=1e-15)
    T = transform_matrix([1.0, 2.0, 3.0], quat)
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-15)
    np.testing.assert_array_equal(T[:3, 3], [1.0, 2.0, 3.0])


def test_frames_from_pose_parameters():
    half = math.sqrt(0.5)
    frames = frames_from_poses({'cam': [0.5, 0.0, 0.4, 0.0, 0.0, half, half]})  # rot_z(90 deg)
    p = point_stamped_to_referring_point(make_point_stamped([0.1, 0.2, 0.3], 'cam'), frames)
    np.testing.assert_allclose(p, [0.3, 0.1, 0.7], atol=1e-12)
    with pytest.raises(MessageError, match='7 values'):
        frames_from_poses({'cam': [0.0, 0.0, 0.0]})
