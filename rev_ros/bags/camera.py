"""The camera model of a bag: intrinsics from camera_info, extrinsics from wherever they are.

Extrinsics (the optical frame's pose in base_link), in order: the project's own `rev.camera`
custom_data; the /tf_static transforms composed along the frame chain from the profile's base
frame to camera_info's frame (e.g. base_link -> camera_link -> camera_color_optical_frame, as a
static transform publisher and realsense2_camera publish them); the profile's calibration YAML.
Without any of them the pose is NaN and only the rgb encoder can train on the bag.
"""
import json
from collections import deque

import numpy as np
import yaml

from rev_ros.bags import layout
from rev_ros.rollout.episode_log import CameraModel


def tf_matrix(transform) -> np.ndarray:
    """(4, 4) from a geometry_msgs/Transform."""
    from scipy.spatial.transform import Rotation
    r = transform.rotation
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    m[:3, 3] = [transform.translation.x, transform.translation.y, transform.translation.z]
    return m


def _frame(name: str) -> str:
    return name.lstrip('/')


def tf_lookup(tf_messages, parent: str, child: str) -> np.ndarray | None:
    """parent_T_child (4, 4) composed along the transforms of TFMessages, or None without a chain.

    Edges may be walked either way (a child-to-parent edge is inverted)."""
    edges = {}
    for msg in tf_messages:
        for tr in msg.transforms:
            p, c = _frame(tr.header.frame_id), _frame(tr.child_frame_id)
            m = tf_matrix(tr.transform)
            edges.setdefault(p, []).append((c, m))
            edges.setdefault(c, []).append((p, np.linalg.inv(m)))
    parent, child = _frame(parent), _frame(child)
    if parent == child:
        return np.eye(4)
    seen, queue = {parent}, deque([(parent, np.eye(4))])
    while queue:
        frame, pose = queue.popleft()
        for nxt, m in edges.get(frame, ()):
            if nxt in seen:
                continue
            if nxt == child:
                return pose @ m
            seen.add(nxt)
            queue.append((nxt, pose @ m))
    return None


def load_calibration(path) -> tuple:
    """(base_T_camera (4, 4), frame_id) from a calibration YAML: `base_T_camera` (4x4 rows) or
    `translation` [x, y, z] m + `rotation_xyzw`, and an optional `frame_id`."""
    from scipy.spatial.transform import Rotation
    try:
        data = yaml.safe_load(open(path).read())
        if 'base_T_camera' in data:
            m = np.asarray(data['base_T_camera'], np.float64).reshape(4, 4)
        else:
            m = np.eye(4)
            m[:3, :3] = Rotation.from_quat(data['rotation_xyzw']).as_matrix()
            m[:3, 3] = data['translation']
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as err:
        raise ValueError(f'cannot read camera calibration {path}: {err}') from err
    return m, str(data.get('frame_id', ''))


def camera_model(infos: list, tf_messages: list, custom: dict, base_frame: str = layout.robot.BASE_FRAME,
                 calibration=None, color_frame: str = '') -> tuple:
    """(CameraModel or None, extrinsics source: 'custom_data' | 'tf_static' | 'calibration' | '').

    Args:
        infos: CameraInfo messages (the first is used); none -> (None, '').
        tf_messages: TFMessages of /tf_static.
        custom: the bag's custom_data.
        base_frame: the frame of the extrinsics.
        calibration: path of a calibration YAML, or None.
        color_frame: the colour frames' frame_id, used when camera_info names none.
    """
    if not infos:
        return None, ''
    info = infos[0]
    frame = info.header.frame_id or color_frame or CameraModel.frame_id
    pose, source = None, ''
    if layout.KEY_CAMERA in custom:
        pose, source = np.asarray(json.loads(custom[layout.KEY_CAMERA])['base_T_camera'], np.float64), 'custom_data'
    if pose is None and tf_messages:
        pose = tf_lookup(tf_messages, base_frame, frame)
        source = 'tf_static' if pose is not None else ''
    if pose is None and calibration:
        pose, cal_frame = load_calibration(calibration)
        frame, source = cal_frame or frame, 'calibration'
    if pose is None:
        pose = np.full((4, 4), np.nan)
    return CameraModel(width=int(info.width), height=int(info.height), k=np.asarray(info.k, np.float64).reshape(3, 3),
                       base_T_camera=pose, frame_id=frame), source
