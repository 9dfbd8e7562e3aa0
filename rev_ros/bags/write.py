"""`write_episode`: an EpisodeLog -> one rosbag2 directory in the layout of `rev_ros.bags.layout`."""
import json

import numpy as np

from rev_ros.arm import robot
from rev_ros.bags import layout, messages
from rev_ros.bags.bag_writer import BagWriter
from rev_ros.rollout.episode_log import EpisodeLog


def episode_custom_data(log: EpisodeLog) -> dict:
    """custom_data entries (str -> str) describing the episode and its camera."""
    data = {layout.KEY_FORMAT: layout.FORMAT_VERSION,
            layout.KEY_EPISODE: json.dumps(log.metadata, default=_json_default, sort_keys=True)}
    if log.camera is not None:
        data[layout.KEY_CAMERA] = camera_json(log.camera.base_T_camera, log.camera.frame_id)
    return data


def camera_json(base_T_camera, frame_id: str) -> str:
    """JSON text of the camera extrinsics entry."""
    return json.dumps({'base_T_camera': np.asarray(base_T_camera, float).tolist(),
                       'frame_id': frame_id, 'parent_frame': robot.BASE_FRAME})


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f'metadata value {value!r} is not JSON serialisable')


def _topics(log: EpisodeLog) -> dict:
    topics = {layout.JOINT_STATES: layout.JOINT_STATE_TYPE,
              layout.JOINT_CTRL_SINGLE: layout.JOINT_STATE_TYPE,
              layout.COLOR_IMAGE: layout.IMAGE_TYPE}
    if log.depth is not None:
        topics[layout.DEPTH_IMAGE] = layout.IMAGE_TYPE
    if log.camera is not None:
        topics[layout.COLOR_CAMERA_INFO] = layout.CAMERA_INFO_TYPE
        topics[layout.TF_STATIC] = layout.TF_TYPE
    if log.targets is not None and len(log.targets):
        topics[layout.TARGET_POSE] = layout.POSE_TYPE
    if log.object_poses is not None and len(log.object_poses):
        topics[layout.OBJECT_POSE] = layout.POSE_TYPE
    return topics


def _joint_messages(log: EpisodeLog):
    for t, q, qd, g in zip(log.joint_times, log.q, log.qd, log.gripper):
        msg = messages.joint_state(t, layout.JOINT_STATE_NAMES, np.append(q, g), np.append(qd, 0.0))
        yield t, layout.JOINT_STATES, msg
    for t, cmd in zip(log.cmd_times, log.cmd):
        yield t, layout.JOINT_CTRL_SINGLE, messages.joint_state(t, (), cmd)
    if log.targets is not None:
        for t, pose in zip(log.target_times, log.targets):
            yield t, layout.TARGET_POSE, messages.pose_stamped(t, pose, robot.BASE_FRAME)
    if log.object_poses is not None:
        for t, pose in zip(log.object_times, log.object_poses):
            yield t, layout.OBJECT_POSE, messages.pose_stamped(t, pose, robot.BASE_FRAME)


def _camera_messages(log: EpisodeLog):
    frame = log.camera.frame_id if log.camera is not None else robot.BASE_FRAME
    for i, t in enumerate(log.image_times):
        yield t, layout.COLOR_IMAGE, messages.rgb_image(t, log.rgb[i], frame)
        if log.depth is not None:
            yield t, layout.DEPTH_IMAGE, messages.depth_image(t, log.depth[i], frame)
        if log.camera is not None:
            yield t, layout.COLOR_CAMERA_INFO, messages.camera_info(t, log.camera)
    if log.camera is not None:
        t0 = float(min(log.joint_times[:1].tolist() + log.image_times[:1].tolist() or [0.0]))
        yield t0, layout.TF_STATIC, messages.tf_static(
            t0, robot.BASE_FRAME, log.camera.frame_id, np.asarray(log.camera.base_T_camera))


def check_log(log: EpisodeLog) -> None:
    """Raise ValueError when the log's arrays disagree in length or shape."""
    t, k = len(log.joint_times), len(log.image_times)
    shapes = {'q': (log.q.shape, (t, 6)), 'qd': (log.qd.shape, (t, 6)),
              'gripper': (log.gripper.shape, (t,)), 'cmd': (log.cmd.shape, (len(log.cmd_times), 7))}
    for name, (got, want) in shapes.items():
        if tuple(got) != want:
            raise ValueError(f'EpisodeLog.{name} has shape {tuple(got)}, expected {want}')
    if log.rgb.ndim != 4 or log.rgb.shape[0] != k or log.rgb.shape[3] != 3 or log.rgb.dtype != np.uint8:
        raise ValueError(f'EpisodeLog.rgb must be ({k}, H, W, 3) uint8, got {log.rgb.shape} {log.rgb.dtype}')
    if log.depth is not None and tuple(log.depth.shape) != tuple(log.rgb.shape[:3]):
        raise ValueError(f'EpisodeLog.depth shape {log.depth.shape} != rgb {log.rgb.shape[:3]}')
    if (log.targets is None) != (log.target_times is None) or (
            log.targets is not None and tuple(np.shape(log.targets)) != (len(log.target_times), 7)):
        raise ValueError('EpisodeLog.targets must be (S, 7) with S = len(target_times), or both None')
    if (log.object_poses is None) != (log.object_times is None) or (
            log.object_poses is not None and tuple(np.shape(log.object_poses)) != (len(log.object_times), 7)):
        raise ValueError('EpisodeLog.object_poses must be (O, 7) with O = len(object_times), or both None')


def write_episode(bag_dir, log: EpisodeLog, storage: str = 'mcap', compress: bool = False):
    """Write one episode as a standard rosbag2 directory.

    Args:
        bag_dir: directory to create (must not exist).
        log: the episode; times in s (>= 0) become header stamps and log times alike.
        storage: 'mcap' or 'sqlite3'.
        compress: zstd chunk compression (mcap only).

    Returns:
        The bag directory as a Path.

    Raises:
        ValueError: inconsistent log arrays or negative times.
        ValueError: compress with sqlite3 storage.
        rosbags.rosbag2.WriterError: `bag_dir` exists already.
    """
    check_log(log)
    stream = sorted(
        ((messages.seconds_to_ns(t), i, topic, msg)
         for i, (t, topic, msg) in enumerate([*_joint_messages(log), *_camera_messages(log)])),
        key=lambda item: item[:2])
    with BagWriter(bag_dir, storage, _topics(log), episode_custom_data(log), compress) as writer:
        for ns, _i, topic, msg in stream:
            writer.write(topic, ns, messages.serialize(msg))
    return writer.path
