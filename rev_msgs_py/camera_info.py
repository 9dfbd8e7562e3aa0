"""sensor_msgs/CameraInfo <-> pinhole intrinsics (K matrix, size, distortion)."""
import numpy as np
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Header

from rev_msgs_py.errors import MessageError, NonFiniteError
from rev_msgs_py.time import as_stamp

PLUMB_BOB = 'plumb_bob'


def camera_info_to_intrinsics(msg: CameraInfo):
    """Read the pinhole model of a CameraInfo.

    Args:
        msg: sensor_msgs/CameraInfo.

    Returns:
        (K, width, height, distortion): K (3, 3) float64 in pixels, width and height in pixels
        (int), distortion (D,) float64 (possibly empty).

    Raises:
        NonFiniteError: K holds NaN or inf.
        MessageError: K is all zero (uncalibrated), or fx/fy are not positive, or the size is 0.
    """
    K = np.asarray(msg.k, dtype=float).reshape(3, 3)
    if not np.all(np.isfinite(K)):
        raise NonFiniteError(f'camera_info.k must be finite, got {K.ravel().tolist()}')
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise MessageError(
            f'camera_info.k needs positive focal lengths, got fx={K[0, 0]}, fy={K[1, 1]} '
            '(an all-zero K means the camera is uncalibrated)')
    if msg.width == 0 or msg.height == 0:
        raise MessageError(f'camera_info size must be nonzero, got width={msg.width}, height={msg.height}')
    return K, int(msg.width), int(msg.height), np.asarray(msg.d, dtype=float)


def intrinsics_to_camera_info(K, width: int, height: int, frame_id: str, stamp=None) -> CameraInfo:
    """Build a CameraInfo for an ideal pinhole camera (plumb_bob, zero distortion, R = I, P = [K|0]).

    Args:
        K: (3, 3) intrinsic matrix in pixels.
        width: image width in pixels.
        height: image height in pixels.
        frame_id: optical frame of the camera.
        stamp: None, float seconds or builtin_interfaces/Time.

    Returns:
        sensor_msgs/CameraInfo.
    """
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3):
        raise MessageError(f'K must have shape (3, 3), got {K.shape}')
    P = np.hstack([K, np.zeros((3, 1))])
    return CameraInfo(
        header=Header(frame_id=frame_id, stamp=as_stamp(stamp)),
        width=int(width), height=int(height), distortion_model=PLUMB_BOB,
        d=[0.0] * 5, k=K.ravel().tolist(), r=np.eye(3).ravel().tolist(), p=P.ravel().tolist())
