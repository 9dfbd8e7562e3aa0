"""recorder_node: records the live topics into one episode bag per episode.

Subscribes (all remappable) to /joint_states, joint_ctrl_single, /camera/color/image_raw,
/camera/depth/image_raw and /camera/color/camera_info, and writes the raw CDR bytes into the
layout of `rev_ros.bags.layout` (bag topics use the canonical names whatever the remapping).
Services: `~/start_episode`, `~/stop_episode` (std_srvs/Trigger), `~/set_success`
(std_srvs/SetBool, marks the current or last episode). Parameter `auto_start` opens an episode
at start-up. Bags are flushed every `flush_period_s` (sqlite3 commit or MCAP chunk, plus
metadata.yaml), so SIGINT/SIGTERM close the bag cleanly and even SIGKILL leaves it readable up
to the last flush (an unclosed MCAP bag needs `read_episode(path, recover=True)`).
"""
import json
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_srvs.srv import SetBool, Trigger

from rev_msgs_py import qos, topics
from rev_ros.bags import layout
from rev_ros.bags.writer import BagWriter, camera_json
from rev_msgs_py.params import declare_from_dataclass
from rev_ros.nodes.runner import run_node

NODE_NAME = 'recorder_node'
# (subscribed topic, bag topic, message class, QoS profile)
STREAMS = (
    (topics.JOINT_STATES, layout.JOINT_STATES, JointState, qos.STATE),
    (topics.JOINT_CTRL_SINGLE, layout.JOINT_CTRL_SINGLE, JointState, qos.COMMANDS),
    (topics.COLOR_IMAGE, layout.COLOR_IMAGE, Image, qos.SENSOR_DATA),
    (topics.DEPTH_IMAGE, layout.DEPTH_IMAGE, Image, qos.SENSOR_DATA),
    (topics.COLOR_CAMERA_INFO, layout.COLOR_CAMERA_INFO, CameraInfo, qos.SENSOR_DATA),
    (topics.TARGET_POSE, layout.TARGET_POSE, PoseStamped, qos.COMMANDS),  # the action labels
)


@dataclass
class RecorderConfig:
    """ROS parameters of the recorder node, all read at start-up.

    Args:
        out_dir: folder receiving one bag directory per episode.
        storage: 'sqlite3' (readable as is after SIGKILL, up to the last flush) or 'mcap' (after SIGKILL,
            salvaged up to the last flush by read_episode(..., recover=True)).
        bag_prefix: bag directory names are `<prefix>_<UTC time>_<index>`.
        auto_start: open an episode as soon as the node starts.
        task: task name stored in the episode metadata ('' = none).
        seed: seed stored in the episode metadata, -1 = none.
        flush_period_s: how often pending messages are made durable and metadata.yaml refreshed, s (> 0).
        record_depth: also record the depth image topic.
        camera_pose: camera optical frame in base_link as x y z (m) qx qy qz qw; all zeros = unknown.
        camera_frame: optical frame name stored with the extrinsics.
    """

    out_dir: str = 'bags'
    storage: str = 'sqlite3'
    bag_prefix: str = 'episode'
    auto_start: bool = False
    task: str = ''
    seed: int = -1
    flush_period_s: float = 0.5
    record_depth: bool = True
    camera_pose: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    camera_frame: str = topics.CAMERA_OPTICAL_FRAME

    def __post_init__(self):
        if self.storage not in layout.STORAGES:
            raise ValueError(f'storage must be one of {layout.STORAGES}, got {self.storage!r}')
        if not self.flush_period_s > 0:
            raise ValueError(f'flush_period_s must be > 0, got {self.flush_period_s}')
        if len(self.camera_pose) != 7:
            raise ValueError(f'camera_pose needs 7 values (x y z qx qy qz qw), got {len(self.camera_pose)}')


READ_ONLY = tuple(f.name for f in fields(RecorderConfig))  # read once at start-up: a change needs a restart


def camera_matrix(pose7) -> np.ndarray | None:
    """(4, 4) pose from x y z qx qy qz qw, or None when the pose is all zeros (unknown)."""
    from scipy.spatial.transform import Rotation
    pose7 = np.asarray(pose7, float)
    if not np.any(pose7):
        return None
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(pose7[3:]).as_matrix()
    m[:3, 3] = pose7[:3]
    return m


class RecorderNode(Node):
    """Writes the subscribed streams into the current episode bag (see module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.config = declare_from_dataclass(self, RecorderConfig(), read_only=READ_ONLY)
        self._writer = None
        self._episode = {}
        self._last_bag = None
        self._index = 0
        self._streams = [s for s in STREAMS if self.config.record_depth or s[1] != layout.DEPTH_IMAGE]
        if self.config.auto_start:  # before subscribing, so the first messages find the bag open
            self.start_episode()
        for sub_topic, bag_topic, msg_cls, profile in self._streams:
            self.create_subscription(msg_cls, sub_topic, self._writer_callback(bag_topic), profile, raw=True)
        self.create_service(Trigger, '~/start_episode', self._on_start)
        self.create_service(Trigger, '~/stop_episode', self._on_stop)
        self.create_service(SetBool, '~/set_success', self._on_set_success)
        self.create_timer(self.config.flush_period_s, self._flush)

    @property
    def recording(self) -> bool:
        """True while an episode bag is open."""
        return self._writer is not None

    def _writer_callback(self, bag_topic: str):
        def callback(raw: bytes):
            if self._writer is None:
                return
            try:
                self._writer.write(bag_topic, self.get_clock().now().nanoseconds, raw)
            except Exception as err:  # disk full, closed storage...: stop, never crash
                self.get_logger().error(f'writing {bag_topic} failed ({err}); stopping the episode')
                self._abandon()
        return callback

    def _new_bag_path(self) -> Path:
        stamp = time.strftime('%Y%m%d_%H%M%S', time.gmtime())
        while True:
            self._index += 1
            path = Path(self.config.out_dir) / f'{self.config.bag_prefix}_{stamp}_{self._index:03d}'
            if not path.exists():
                return path

    def _custom_data(self) -> dict:
        data = {layout.KEY_FORMAT: layout.FORMAT_VERSION, layout.KEY_EPISODE: json.dumps(self._episode)}
        extrinsics = camera_matrix(self.config.camera_pose)
        if extrinsics is not None:
            data[layout.KEY_CAMERA] = camera_json(extrinsics, self.config.camera_frame)
        return data

    def start_episode(self) -> Path:
        """Open a new episode bag and return its path (RuntimeError while one is open)."""
        if self._writer is not None:
            raise RuntimeError(f'an episode is already being recorded to {self._writer.path}')
        self._episode = {'task': self.config.task, 'seed': self.config.seed, 'success': None,
                         'source': NODE_NAME, 'start_wall_time': time.time()}
        path = self._new_bag_path()
        path.parent.mkdir(parents=True, exist_ok=True)
        bag_topics = {bag: layout.TOPIC_TYPES[bag] for _s, bag, _c, _q in self._streams}
        self._writer = BagWriter(path, self.config.storage, bag_topics, self._custom_data())
        self.get_logger().info(f'recording episode to {path} ({self.config.storage})')
        return path

    def stop_episode(self, reason: str = 'service') -> Path:
        """Close the open episode bag and return its path (RuntimeError when none is open)."""
        if self._writer is None:
            raise RuntimeError('no episode is being recorded')
        writer, self._writer = self._writer, None
        self._episode.update(stop_reason=reason, stop_wall_time=time.time())
        writer.set_custom_data(layout.KEY_EPISODE, json.dumps(self._episode))
        writer.close()
        self._last_bag = writer.path
        counts = ', '.join(f'{bag}: {writer.count(bag)}' for _s, bag, _c, _q in self._streams)
        self.get_logger().info(f'closed {writer.path} ({counts})')
        return writer.path

    def _abandon(self) -> None:
        writer, self._writer = self._writer, None
        try:
            writer.flush()
        except Exception as err:
            self.get_logger().error(f'could not flush {writer.path}: {err}')

    def _flush(self) -> None:
        if self._writer is not None:
            try:
                self._writer.flush()
            except Exception as err:
                self.get_logger().error(f'flush of {self._writer.path} failed ({err}); stopping')
                self._abandon()

    def _on_start(self, _request, response):
        try:
            response.message = str(self.start_episode())
            response.success = True
        except (RuntimeError, OSError, ValueError) as err:
            response.success, response.message = False, str(err)
            self.get_logger().warn(f'start_episode refused: {err}', throttle_duration_sec=1.0)
        return response

    def _on_stop(self, _request, response):
        try:
            response.message = str(self.stop_episode())
            response.success = True
        except (RuntimeError, OSError) as err:
            response.success, response.message = False, str(err)
            self.get_logger().warn(f'stop_episode refused: {err}', throttle_duration_sec=1.0)
        return response

    def _on_set_success(self, request, response):
        self._episode['success'] = bool(request.data)
        if self._writer is not None:
            self._writer.set_custom_data(layout.KEY_EPISODE, json.dumps(self._episode))
            response.success, response.message = True, f'marked {self._writer.path}'
        else:
            response.success, response.message = False, 'no episode is being recorded'
            if self._last_bag is not None:
                response.message += f' (the last one, {self._last_bag}, is already closed)'
        return response

    def shutdown(self) -> None:
        """Close an open episode (called on Ctrl-C / SIGTERM)."""
        if self._writer is not None:
            self.stop_episode(reason='shutdown')


RECORDER_STOP_DEADLINE_S = 60.0  # s from SIGINT / SIGTERM until a hung clean-up is ended (see run_node)


def main(args=None):
    """Entry point of `ros2 run rev_ros recorder_node`."""
    # the SingleThreadedExecutor even with REV_EXECUTOR=events: with the EventsExecutor one
    # fresh-clone run lost the first two joint states published after the recorder's
    # subscriptions matched (test_recorder_node.py); a later run lost four the same way with the
    # SingleThreadedExecutor, so the cause was more likely the test's race than the executor.
    # A longer stop deadline than the other nodes: closing the open bag must not be cut short.
    return run_node(NODE_NAME, __doc__, RecorderConfig(), RecorderNode, args, on_exit=lambda n: n.shutdown(),
                    executor='single', stop_deadline_s=RECORDER_STOP_DEADLINE_S)


if __name__ == '__main__':
    raise SystemExit(main())
