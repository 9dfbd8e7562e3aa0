"""rev_msgs_py: the wire layer of ReV-ROS.

Topic and frame names (`topics`), named QoS profiles (`qos`), and message <-> numpy converters
with validation that raises typed errors (`errors`). Imports message classes and numpy only:
nothing here creates a node or spins.
"""
from rev_msgs_py import qos, topics
from rev_msgs_py.camera_info import camera_info_to_intrinsics, intrinsics_to_camera_info
from rev_msgs_py.errors import (FrameError, ImageFormatError, JointStateError, MessageError, NonFiniteError,
                                OutOfRangeError)
from rev_msgs_py.geometry import (
    frames_from_poses, make_point_stamped, point_stamped_to_referring_point, pose7_to_pose_stamped, pose_msg_to_pose,
    pose_stamped_to_pose, pose_stamped_to_pose7, pose_to_pose_msg, pose_to_pose_stamped, transform_matrix)
from rev_msgs_py.image import image_to_numpy, numpy_to_image, to_rgb
from rev_msgs_py.joint_state import build_joint_state, joint_positions, joint_velocities
from rev_msgs_py.status import make_status, status_level, status_values
from rev_msgs_py.time import seconds_to_stamp, stamp_to_seconds
from rev_msgs_py.viz import (
    anchors_marker, delete_all_marker, make_marker_array, make_path, referring_point_marker,
    tcp_path_marker, text_marker)

__all__ = [
    'qos', 'topics',
    'MessageError', 'NonFiniteError', 'OutOfRangeError', 'FrameError', 'ImageFormatError', 'JointStateError',
    'image_to_numpy', 'numpy_to_image', 'to_rgb',
    'camera_info_to_intrinsics', 'intrinsics_to_camera_info',
    'joint_positions', 'joint_velocities', 'build_joint_state',
    'point_stamped_to_referring_point', 'make_point_stamped', 'pose_stamped_to_pose',
    'pose_to_pose_stamped', 'pose_msg_to_pose', 'pose_to_pose_msg', 'pose7_to_pose_stamped',
    'pose_stamped_to_pose7', 'transform_matrix', 'frames_from_poses',
    'make_path', 'make_marker_array', 'referring_point_marker', 'tcp_path_marker', 'anchors_marker',
    'text_marker', 'delete_all_marker',
    'make_status', 'status_values', 'status_level',
    'stamp_to_seconds', 'seconds_to_stamp',
]
