"""numpy <-> rosbags message dataclasses for the bag topics (no rclpy).

Messages are the rosbags typestore classes of ROS 2 Jazzy, serialised as CDR; they are
byte-compatible with what rclpy publishes, so bags from either side read the same way.
"""
from functools import lru_cache

import numpy as np
from rosbags.typesys import Stores, get_typestore

from rev_ros.bags import layout

NS_PER_S = 1_000_000_000
# encoding -> (channels, numpy dtype) for the colour and depth encodings the reader accepts.
COLOR_ENCODINGS = {'rgb8': 3, 'bgr8': 3, 'rgba8': 4, 'bgra8': 4, 'mono8': 1}
DEPTH_ENCODINGS = {'32FC1': np.dtype('float32'), '16UC1': np.dtype('uint16')}


@lru_cache(maxsize=1)
def typestore():
    """The ROS 2 Jazzy typestore (cached; building it takes ~0.1 s)."""
    return get_typestore(Stores.ROS2_JAZZY)


def _cls(name: str):
    return typestore().types[name]


def seconds_to_ns(t: float) -> int:
    """Nanoseconds of a non-negative time in s; raises ValueError for a negative time."""
    if not np.isfinite(t) or t < 0:
        raise ValueError(f'bag times must be finite and >= 0 s, got {t!r}')
    return int(round(float(t) * NS_PER_S))


def header(t: float, frame_id: str = ''):
    """std_msgs/Header with stamp `t` (s)."""
    sec, nanosec = divmod(seconds_to_ns(t), NS_PER_S)
    time = _cls('builtin_interfaces/msg/Time')(sec=sec, nanosec=nanosec)
    return _cls('std_msgs/msg/Header')(stamp=time, frame_id=frame_id)


def stamp_seconds(msg) -> float:
    """Header stamp of `msg` in s."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def joint_state(t: float, names, position, velocity=()):
    """sensor_msgs/JointState.

    Args:
        t: stamp in s.
        names: joint names (may be empty, as on joint_ctrl_single).
        position: (J,) positions.
        velocity: (J,) velocities or empty.
    """
    return _cls(layout.JOINT_STATE_TYPE)(
        header=header(t), name=list(names), position=np.asarray(position, np.float64),
        velocity=np.asarray(velocity, np.float64), effort=np.zeros(0, np.float64))


def rgb_image(t: float, rgb: np.ndarray, frame_id: str):
    """sensor_msgs/Image rgb8 from an (H, W, 3) uint8 array."""
    h, w, _ = rgb.shape
    return _cls(layout.IMAGE_TYPE)(
        header=header(t, frame_id), height=h, width=w, encoding='rgb8', is_bigendian=0,
        step=w * 3, data=np.ascontiguousarray(rgb, np.uint8).reshape(-1))


def depth_image(t: float, depth: np.ndarray, frame_id: str):
    """sensor_msgs/Image 32FC1 from an (H, W) float32 array in m."""
    h, w = depth.shape
    raw = np.ascontiguousarray(depth, '<f4').view(np.uint8).reshape(-1)
    return _cls(layout.IMAGE_TYPE)(
        header=header(t, frame_id), height=h, width=w, encoding='32FC1', is_bigendian=0,
        step=w * 4, data=raw)


def camera_info(t: float, camera):
    """sensor_msgs/CameraInfo of a `CameraModel` (no distortion, P = [K | 0])."""
    k = np.asarray(camera.k, np.float64).reshape(3, 3)
    p = np.zeros((3, 4))
    p[:, :3] = k
    roi = _cls('sensor_msgs/msg/RegionOfInterest')(
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return _cls(layout.CAMERA_INFO_TYPE)(
        header=header(t, camera.frame_id), height=int(camera.height), width=int(camera.width),
        distortion_model='plumb_bob', d=np.zeros(5), k=k.reshape(-1), r=np.eye(3).reshape(-1),
        p=p.reshape(-1), binning_x=0, binning_y=0, roi=roi)


def tf_static(t: float, parent: str, child: str, matrix: np.ndarray):
    """tf2_msgs/TFMessage with the one transform parent -> child from a (4, 4) pose."""
    from scipy.spatial.transform import Rotation
    qx, qy, qz, qw = Rotation.from_matrix(matrix[:3, :3]).as_quat()
    types = typestore().types
    tr = types['geometry_msgs/msg/Transform'](
        translation=types['geometry_msgs/msg/Vector3'](*map(float, matrix[:3, 3])),
        rotation=types['geometry_msgs/msg/Quaternion'](x=qx, y=qy, z=qz, w=qw))
    stamped = types['geometry_msgs/msg/TransformStamped'](
        header=header(t, parent), child_frame_id=child, transform=tr)
    return _cls(layout.TF_TYPE)(transforms=[stamped])


def pose_stamped(t: float, pose7, frame_id: str):
    """geometry_msgs/PoseStamped from x y z qx qy qz qw (m)."""
    types = typestore().types
    x, y, z, qx, qy, qz, qw = (float(v) for v in pose7)
    pose = types['geometry_msgs/msg/Pose'](position=types['geometry_msgs/msg/Point'](x=x, y=y, z=z),
                                           orientation=types['geometry_msgs/msg/Quaternion'](x=qx, y=qy, z=qz, w=qw))
    return _cls(layout.POSE_TYPE)(header=header(t, frame_id), pose=pose)


def pose7(msg) -> np.ndarray:
    """(7,) x y z qx qy qz qw of a PoseStamped."""
    p, o = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w], np.float64)


def serialize(msg) -> bytes:
    """CDR bytes of a typestore message."""
    return bytes(typestore().serialize_cdr(msg, msg.__msgtype__))


def deserialize(data: bytes, msgtype: str):
    """Typestore message from CDR bytes."""
    return typestore().deserialize_cdr(data, msgtype)


def _rows(msg, row_bytes: int) -> np.ndarray:
    """(H, row_bytes) uint8 view of an image's data honouring `step` padding."""
    if msg.step < row_bytes:
        raise ValueError(f'step {msg.step} < width*pixel size {row_bytes}')
    data = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data,
                         np.uint8)
    if data.size < msg.step * msg.height:
        raise ValueError(f'data has {data.size} bytes, step*height needs {msg.step * msg.height}')
    return data[:msg.step * msg.height].reshape(msg.height, msg.step)[:, :row_bytes]


def decode_color(msg) -> np.ndarray:
    """(H, W, 3) uint8 RGB from an Image in one of COLOR_ENCODINGS.

    Raises:
        ValueError: unsupported encoding or inconsistent step / size / data length.
    """
    channels = COLOR_ENCODINGS.get(msg.encoding)
    if channels is None:
        raise ValueError(f'unsupported colour encoding {msg.encoding!r}; known {sorted(COLOR_ENCODINGS)}')
    pix = _rows(msg, msg.width * channels).reshape(msg.height, msg.width, channels)
    if channels == 1:
        return np.repeat(pix, 3, axis=2)
    if msg.encoding.startswith('bgr'):
        pix = pix[..., 2::-1]
    return np.ascontiguousarray(pix[..., :3])


def decode_depth(msg) -> np.ndarray:
    """(H, W) float32 depth in m from a 32FC1 (m) or 16UC1 (mm) Image."""
    dtype = DEPTH_ENCODINGS.get(msg.encoding)
    if dtype is None:
        raise ValueError(f'unsupported depth encoding {msg.encoding!r}; known {sorted(DEPTH_ENCODINGS)}')
    dtype = dtype.newbyteorder('>' if msg.is_bigendian else '<')
    rows = _rows(msg, msg.width * dtype.itemsize)
    depth = np.ascontiguousarray(rows).view(dtype).reshape(msg.height, msg.width).astype(np.float32)
    return depth * 1e-3 if msg.encoding == '16UC1' else depth


def decode_compressed(msg) -> np.ndarray:
    """(H, W, 3) uint8 RGB from a sensor_msgs/CompressedImage (jpeg or png, as image_transport's
    compressed plugin writes it: the encoded pixels are BGR, or grey).

    Raises:
        ValueError: the data does not decode as an image.
    """
    import cv2
    data = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data, np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if img is None:
        raise ValueError(f'compressed image ({msg.format or "no format"}) does not decode')
    if img.dtype != np.uint8:
        raise ValueError(f'compressed colour image has {img.dtype} pixels, expected 8-bit')
    if img.ndim == 2:
        return np.repeat(img[..., None], 3, axis=2)
    return np.ascontiguousarray(img[..., 2::-1])
