"""geometry_msgs <-> numpy: referring points, poses, and 4x4 transforms.

Poses are position (3,) in m and a unit quaternion (4,) x y z w with w >= 0 (docs/INTERFACES.md).
"""
import numpy as np
from geometry_msgs.msg import Point, PointStamped, Pose, PoseStamped, Quaternion
from std_msgs.msg import Header

from rev_msgs_py.errors import FrameError, MessageError, NonFiniteError, OutOfRangeError
from rev_msgs_py.time import as_stamp
from rev_msgs_py.topics import BASE_FRAME

MIN_QUATERNION_NORM = 1e-6
MAX_QUATERNION_NORM = 1e6  # larger is garbage (and squares of components > ~1.3e154 overflow)
MAX_COORDINATE_M = 1e6  # |x|, |y|, |z| of points, positions and translations


def _finite(values, field: str, bound: float = MAX_COORDINATE_M) -> np.ndarray:
    """values as a float array; NaN/inf -> NonFiniteError, |value| > bound -> OutOfRangeError."""
    array = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(array)):
        raise NonFiniteError(f'{field} must be finite, got {array.tolist()}')
    if np.any(np.abs(array) > bound):
        raise OutOfRangeError(f'{field} must stay within +-{bound:g}, got up to {np.max(np.abs(array)):.3g}')
    return array


def _norm(values: np.ndarray) -> float:
    """Euclidean norm that cannot overflow (scaled by the largest entry first)."""
    scale = float(np.max(np.abs(values))) if values.size else 0.0
    return 0.0 if scale == 0.0 else scale * float(np.linalg.norm(values / scale))


def normalise_quaternion(quat_xyzw, field: str = 'orientation') -> np.ndarray:
    """Unit quaternion (4,) x y z w with w >= 0.

    Raises:
        NonFiniteError: NaN or inf entries.
        MessageError: norm <= 1e-6 (no rotation can be read from it).
        OutOfRangeError: norm > 1e6 (garbage; its square would overflow above ~1.3e154).
    """
    q = _finite(quat_xyzw, field, bound=np.inf).reshape(4)
    norm = _norm(q)
    if norm <= MIN_QUATERNION_NORM:
        raise MessageError(f'{field} quaternion has norm {norm:.3g} <= {MIN_QUATERNION_NORM}: {q.tolist()}')
    if norm > MAX_QUATERNION_NORM:
        raise OutOfRangeError(f'{field} quaternion has norm {norm:.3g} > {MAX_QUATERNION_NORM:g}')
    q = q / norm
    return -q if q[3] < 0 else q


def quaternion_to_matrix(quat_xyzw) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (4,) x y z w (normalised first)."""
    x, y, z, w = normalise_quaternion(quat_xyzw)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def transform_matrix(position, quat_xyzw) -> np.ndarray:
    """Homogeneous transform (4, 4) from a translation (3,) m and a quaternion (4,) x y z w."""
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(quat_xyzw)
    T[:3, 3] = _finite(position, 'position').reshape(3)
    return T


def frames_from_poses(frame_poses) -> dict:
    """Known-frame table for point_stamped_to_referring_point from pose vectors (e.g. ROS parameters).

    Args:
        frame_poses: {frame_id: (7,) x y z qx qy qz qw}, the pose of each frame in base_link.

    Returns:
        {frame_id: base_T_frame (4, 4)}.

    Raises:
        MessageError: a pose does not have 7 values, or its quaternion is degenerate.
        NonFiniteError: a pose holds NaN or inf.
    """
    frames = {}
    for frame_id, pose in frame_poses.items():
        pose = np.asarray(pose, dtype=float).ravel()
        if pose.size != 7:
            raise MessageError(f'pose of frame {frame_id!r} needs 7 values (x y z qx qy qz qw), got {pose.size}')
        frames[frame_id] = transform_matrix(pose[:3], pose[3:])
    return frames


def _frame_transform(frame_id: str, known_frames) -> np.ndarray:
    if not frame_id:
        raise FrameError('header.frame_id is empty; expected base_link or a configured frame')
    frames = {BASE_FRAME: np.eye(4), **(known_frames or {})}
    if frame_id not in frames:
        raise FrameError(f'header.frame_id {frame_id!r} is unknown; known frames: {sorted(frames)}')
    T = np.asarray(frames[frame_id], dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise FrameError(f'transform configured for frame {frame_id!r} is not a finite 4x4 matrix')
    return T


def point_stamped_to_referring_point(msg: PointStamped, known_frames=None) -> np.ndarray:
    """Validate a referring point and express it in base_link.

    The stamp is deliberately not checked: a point clicked or published once stays valid.

    Args:
        msg: geometry_msgs/PointStamped.
        known_frames: optional {frame_id: base_T_frame (4, 4)}; base_link is always known.

    Returns:
        (3,) float64 point in base_link, m.

    Raises:
        NonFiniteError: x, y or z is NaN or inf.
        FrameError: frame_id empty or not base_link / a known frame.
    """
    p = _finite([msg.point.x, msg.point.y, msg.point.z], 'point (x, y, z)')
    T = _frame_transform(msg.header.frame_id, known_frames)
    return T[:3, :3] @ p + T[:3, 3]


def make_point_stamped(point, frame_id: str = BASE_FRAME, stamp=None) -> PointStamped:
    """PointStamped from a (3,) point in m."""
    x, y, z = (float(v) for v in np.asarray(point, dtype=float).reshape(3))
    return PointStamped(header=Header(frame_id=frame_id, stamp=as_stamp(stamp)), point=Point(x=x, y=y, z=z))


def pose_msg_to_pose(msg: Pose, field: str = 'pose'):
    """geometry_msgs/Pose (no header, e.g. the driver's end_pose) -> (position (3,), quat_xyzw (4,)).

    Raises:
        NonFiniteError: NaN or inf in position or orientation.
        MessageError: quaternion norm <= 1e-6.
    """
    p, o = msg.position, msg.orientation
    position = _finite([p.x, p.y, p.z], f'{field}.position')
    quat = normalise_quaternion([o.x, o.y, o.z, o.w], f'{field}.orientation')
    return position, quat


def pose_to_pose_msg(position, quat_xyzw) -> Pose:
    """geometry_msgs/Pose from position (3,) m and quaternion (4,) x y z w (normalised)."""
    x, y, z = (float(v) for v in _finite(position, 'position').reshape(3))
    qx, qy, qz, qw = (float(v) for v in normalise_quaternion(quat_xyzw))
    return Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def pose_stamped_to_pose(msg: PoseStamped, expected_frame=None):
    """Validate a PoseStamped -> (position (3,) m, quat_xyzw (4,) unit, w >= 0).

    Args:
        msg: geometry_msgs/PoseStamped.
        expected_frame: when given, header.frame_id must equal it.

    Raises:
        NonFiniteError, MessageError: as pose_msg_to_pose.
        FrameError: frame_id differs from expected_frame.
    """
    if expected_frame is not None and msg.header.frame_id != expected_frame:
        raise FrameError(f'header.frame_id is {msg.header.frame_id!r}, expected {expected_frame!r}')
    return pose_msg_to_pose(msg.pose)


def pose_to_pose_stamped(position, quat_xyzw, frame_id: str = BASE_FRAME, stamp=None) -> PoseStamped:
    """PoseStamped from position (3,) m and quaternion (4,) x y z w."""
    return PoseStamped(header=Header(frame_id=frame_id, stamp=as_stamp(stamp)),
                       pose=pose_to_pose_msg(position, quat_xyzw))


def pose7_to_pose_stamped(pose7, frame_id: str = BASE_FRAME, stamp=None) -> PoseStamped:
    """PoseStamped from a (7,) pose vector x y z qx qy qz qw."""
    pose7 = np.asarray(pose7, dtype=float).reshape(7)
    return pose_to_pose_stamped(pose7[:3], pose7[3:], frame_id, stamp)


def pose_stamped_to_pose7(msg: PoseStamped, expected_frame=None) -> np.ndarray:
    """(7,) pose vector x y z qx qy qz qw (unit, qw >= 0) of a validated PoseStamped."""
    return np.concatenate(pose_stamped_to_pose(msg, expected_frame))
