"""Episode bags written with rosbags: `BagWriter` (stays readable if the process dies) and
`write_episode` (an EpisodeLog -> one rosbag2 directory in the layout of `rev_ros.bags.layout`).

rosbags' Writer writes metadata.yaml only on close, and its sqlite3 storage keeps one
transaction open for the whole bag, so a killed process would leave an unreadable bag.
`BagWriter.flush()` commits the sqlite3 transaction and (re)writes metadata.yaml atomically
with the counts so far; the recorder calls it periodically. A killed recorder therefore leaves
a bag with every message up to the last flush and a metadata.yaml listing every topic (counts
may be stale, which rosbags' reader tolerates). MCAP storage writes its index only on close:
after a kill, `flush()` has left complete chunks that `read_episode(..., recover=True)`
salvages (`rev_ros.bags.mcap_recovery`); plain readers need sqlite3 or a clean close.
"""
import json
from io import StringIO
from pathlib import Path

import numpy as np
from rosbags.interfaces import ConnectionExtRosbag2
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9
from ruamel.yaml import YAML

from rev_ros.arm import robot
from rev_ros.bags import layout, messages
from rev_ros.rollout.episode_log import EpisodeLog

PLUGINS = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
SQLITE_CACHE_KIB = 262144  # page cache large enough that a transaction never spills to the file


class BagWriter:
    """Writes one episode bag with the layout's topics.

    Args:
        bag_dir: directory to create (must not exist).
        storage: 'mcap' or 'sqlite3'.
        topics: topic -> message type of the connections to create, in order.
        custom_data: str -> str entries for the metadata custom_data.
        compress: zstd-compress the MCAP chunks (MCAP only; readers decompress transparently).
    """

    def __init__(self, bag_dir, storage: str, topics: dict, custom_data: dict | None = None,
                 compress: bool = False):
        if storage not in PLUGINS:
            raise ValueError(f'storage must be one of {sorted(PLUGINS)}, got {storage!r}')
        if compress and storage != 'mcap':
            raise ValueError('compression is supported for mcap storage only')
        self.path = Path(bag_dir)
        self.storage = storage
        self._writer = Writer(self.path, version=layout.ROSBAG2_VERSION, storage_plugin=PLUGINS[storage])
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, value)
        self._writer.open()
        if storage == 'sqlite3':
            self._writer.storage.conn.execute(f'PRAGMA cache_size=-{SQLITE_CACHE_KIB}')
        self._connections = {
            topic: self._writer.add_connection(topic, msgtype, typestore=messages.typestore())
            for topic, msgtype in topics.items()}
        self.flush()

    def set_custom_data(self, key: str, value) -> None:
        """Set a custom_data entry; non-string values are stored as JSON."""
        self._writer.set_custom_data(key, value if isinstance(value, str) else json.dumps(value))

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        """Append one CDR-serialised message to `topic` at log time `log_time_ns`."""
        self._writer.write(self._connections[topic], int(log_time_ns), data)

    def count(self, topic: str) -> int:
        """Messages written to `topic` so far."""
        return self._writer.counts[self._connections[topic].id]

    def flush(self) -> None:
        """Make everything written so far durable and describe it in metadata.yaml."""
        storage = self._writer.storage
        if self.storage == 'sqlite3':
            storage.conn.commit()
        elif storage.chunk.msgs:  # mcap: write the pending chunk so a salvage scan finds it
            storage.close_chunk()
            storage.bio.flush()
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(self._metadata_text(), 'utf8')
        tmp.replace(self.path / 'metadata.yaml')

    def close(self) -> None:
        """Finish the bag (index, final metadata.yaml)."""
        self._writer.close()

    def _metadata_text(self) -> str:
        w = self._writer
        count = sum(w.counts.values())
        start = w.min_timestamp if count else 0
        duration = max(0, w.max_timestamp - w.min_timestamp) if count else 0
        topics = [{
            'topic_metadata': {
                'name': c.topic, 'type': c.msgtype,
                'serialization_format': c.ext.serialization_format,
                'offered_qos_profiles': dump_qos_v9(c.ext.offered_qos_profiles),
                'type_description_hash': c.digest},
            'message_count': w.counts[c.id]}
            for c in w.connections if isinstance(c.ext, ConnectionExtRosbag2)]
        name = w.storage.path.name
        info = {
            'version': w.version, 'storage_identifier': self.storage,
            'relative_file_paths': [name], 'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start}, 'message_count': count,
            'topics_with_message_count': topics, 'compression_format': '', 'compression_mode': '',
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': dict(w.custom_data) or None, 'ros_distro': 'rosbags'}
        yaml = YAML(typ='safe')
        yaml.default_flow_style = False
        out = StringIO()
        yaml.dump({'rosbag2_bagfile_information': info}, out)
        return out.getvalue()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self._writer.abort()
        return False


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
