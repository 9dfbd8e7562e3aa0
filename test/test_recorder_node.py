"""recorder_node over real DDS: bags survive Ctrl-C, SIGTERM and SIGKILL; services start/stop episodes."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_srvs.srv import Trigger

from rev_msgs_py import qos, topics
from rev_msgs_py.camera_info import intrinsics_to_camera_info
from rev_msgs_py.image import numpy_to_image
from rev_msgs_py.joint_state import build_joint_state
from rev_ros.bags import find_bags, layout, read_episode
from rev_ros.nodes.recorder_node import NODE_NAME
from rev_ros.paths import config_path

pytestmark = [pytest.mark.ros]

RATE_HZ = 30.0
FLUSH_S = 0.2
NAMES = list(layout.JOINT_STATE_NAMES)
SIZE = 16
K = np.array([[20.0, 0, 8], [0, 20.0, 8], [0, 0, 1]])
CAMERA_POSE = (0.5, 0.0, 0.6, 1.0, 0.0, 0.0, 0.0)  # x y z, qx qy qz qw: 180 deg about x


def frame(i: int) -> np.ndarray:
    """A small rgb8 frame whose pixels encode its index."""
    img = np.zeros((SIZE, SIZE, 3), np.uint8)
    img[..., 0], img[..., 1], img[..., 2] = i % 256, np.arange(SIZE)[None, :], np.arange(SIZE)[:, None]
    return img


class Publisher:
    """The test's side: publishes joint states and images on namespaced topics."""

    def __init__(self, ns: str):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('recorder_test_pub', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.joints = self.node.create_publisher(JointState, f'{ns}/{topics.JOINT_STATES}', qos.STATE)
        self.images = self.node.create_publisher(Image, f'{ns}/{topics.COLOR_IMAGE}', qos.SENSOR_DATA)
        self.infos = self.node.create_publisher(CameraInfo, f'{ns}/{topics.COLOR_CAMERA_INFO}', qos.SENSOR_DATA)
        self.cmds = self.node.create_publisher(JointState, f'{ns}/{topics.JOINT_CTRL_SINGLE}', qos.COMMANDS)
        self.targets = self.node.create_publisher(PoseStamped, f'{ns}/{topics.TARGET_POSE}', qos.COMMANDS)
        self.ns = ns
        self.stamps = []

    def wait_matched(self, proc, timeout=30.0):
        deadline = time.monotonic() + timeout
        pubs = (self.joints, self.images, self.infos, self.cmds, self.targets)
        while min(p.get_subscription_count() for p in pubs) < 1:
            assert proc.poll() is None, proc.stdout.read().decode(errors='replace')
            assert time.monotonic() < deadline, 'recorder never subscribed'
            self.executor.spin_once(timeout_sec=0.05)

    def publish_for(self, seconds: float, until=None):
        """Publish at RATE_HZ for `seconds`; stamps continue from the last call."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            i = len(self.stamps)
            t = 1.0 + i / RATE_HZ
            q = np.append(np.full(6, 0.01 * i), 0.05)
            self.joints.publish(build_joint_state(NAMES, q, np.zeros(7), stamp=t))
            self.images.publish(numpy_to_image(frame(i), 'rgb8', topics.CAMERA_OPTICAL_FRAME, stamp=t))
            self.infos.publish(intrinsics_to_camera_info(K, SIZE, SIZE, topics.CAMERA_OPTICAL_FRAME, stamp=t))
            self.cmds.publish(build_joint_state(NAMES, np.append(q[:6], 0.08 * (i % 2)), stamp=t))
            target = PoseStamped()
            target.header.stamp.sec, target.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
            target.header.frame_id = 'base_link'
            target.pose.position.x, target.pose.orientation.w = 0.3 + 0.001 * i, 1.0
            self.targets.publish(target)
            self.stamps.append(t)
            time.sleep(1.0 / RATE_HZ)

    def call(self, service: str, timeout=10.0):
        client = self.node.create_client(Trigger, service)
        assert client.wait_for_service(timeout_sec=timeout), f'{service} not offered'
        future = client.call_async(Trigger.Request())
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        return future.result()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def start_recorder(tmp_path, ns: str, auto_start: bool, storage: str = 'sqlite3'):
    remaps = []
    for topic in (topics.JOINT_STATES, topics.JOINT_CTRL_SINGLE, topics.COLOR_IMAGE,
                  topics.DEPTH_IMAGE, topics.COLOR_CAMERA_INFO, topics.TARGET_POSE):
        remaps += ['-r', f'{topic}:={ns}{"" if topic.startswith("/") else "/"}{topic}']
    name = f'recorder_{os.getpid()}'
    params = yaml.safe_load(config_path('nodes', 'recorder.yaml').read_text())
    (tmp_path / 'params.yaml').write_text(yaml.safe_dump({name: params[NODE_NAME]}))
    cmd = [sys.executable, '-m', 'rev_ros.nodes.recorder_node', '--ros-args', '-r', f'__node:={name}',
           '--params-file', str(tmp_path / 'params.yaml'), '-p', f'out_dir:={tmp_path / "bags"}',
           '-p', f'auto_start:={str(auto_start).lower()}', '-p', 'task:=lift', '-p', 'seed:=7',
           '-p', f'flush_period_s:={FLUSH_S}', '-p', f'camera_pose:={list(CAMERA_POSE)}',
           '-p', f'storage:={storage}', *remaps]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


@pytest.fixture
def rig(tmp_path):
    ns = f'/rec_test_{os.getpid()}'
    pub = Publisher(ns)
    procs = []

    def launch(auto_start=True, storage='sqlite3'):
        proc = start_recorder(tmp_path, ns, auto_start, storage)
        procs.append(proc)
        pub.wait_matched(proc)
        # the publisher side matches first; give the recorder's readers time to match the writers
        # too (a fresh-clone run lost the first 4 samples published right after this point)
        pub.executor.spin_once(timeout_sec=0.0)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            pub.executor.spin_once(timeout_sec=0.05)
        return proc
    try:
        yield tmp_path, pub, launch
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=5)
        pub.close()


def read_only_bag(tmp_path, recover=False):
    bags = find_bags(tmp_path / 'bags')
    assert len(bags) == 1, bags
    return read_episode(bags[0], recover=recover)


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_sigkill_leaves_bag_readable_up_to_last_flush(rig, storage):
    """sqlite3 bags read as they are; an unclosed mcap is salvaged with recover=True."""
    tmp_path, pub, launch = rig
    proc = launch(auto_start=True, storage=storage)
    pub.publish_for(1.5)
    kill_index = len(pub.stamps)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=5)
    pub.publish_for(0.2)  # published after the kill: must not be there
    log = read_only_bag(tmp_path, recover=storage == 'mcap')
    n = len(log.joint_times)
    assert n <= kill_index
    # Everything older than two flush periods (plus DDS slack) before the kill is durable.
    assert n >= kill_index - int((2 * FLUSH_S + 0.5) * RATE_HZ), (n, kill_index)
    np.testing.assert_allclose(log.joint_times, pub.stamps[:n], atol=1e-9)  # a clean prefix
    np.testing.assert_allclose(log.q[:, 0], 0.01 * np.arange(n))
    first = int(round((log.image_times[0] - 1.0) * RATE_HZ))
    np.testing.assert_array_equal(log.rgb[0], frame(first))
    assert log.metadata['task'] == 'lift' and log.metadata['seed'] == 7


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_closes_bag_cleanly(rig, sig):
    tmp_path, pub, launch = rig
    proc = launch(auto_start=True)
    pub.publish_for(1.0)
    time.sleep(0.3)  # let the last messages arrive
    proc.send_signal(sig)
    assert proc.wait(timeout=15) == 0, proc.stdout.read().decode(errors='replace')
    log = read_only_bag(tmp_path)
    np.testing.assert_allclose(log.joint_times, pub.stamps, atol=1e-9)  # reliable: every sample
    # best effort (sensor-data QoS): a loaded machine drops some; most must arrive
    assert len(log.image_times) >= 0.5 * len(pub.stamps)
    np.testing.assert_allclose(log.cmd_times, pub.stamps, atol=1e-9)
    np.testing.assert_allclose(log.cmd[:, 6], 0.08 * (np.arange(len(pub.stamps)) % 2))
    np.testing.assert_array_equal(log.camera.k, K)
    np.testing.assert_allclose(log.camera.base_T_camera[:3, 3], CAMERA_POSE[:3])
    np.testing.assert_allclose(log.camera.base_T_camera[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    assert log.metadata['stop_reason'] == 'shutdown'


def test_services_start_and_stop_episodes(rig):
    tmp_path, pub, launch = rig
    proc = launch(auto_start=False)
    name = f'/recorder_{os.getpid()}'
    assert not pub.call(f'{name}/stop_episode').success  # nothing to stop yet
    for _episode in range(2):
        assert pub.call(f'{name}/start_episode').success
        assert not pub.call(f'{name}/start_episode').success  # one at a time
        pub.publish_for(0.5)
        time.sleep(0.3)
        reply = pub.call(f'{name}/stop_episode')
        assert reply.success, reply.message
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=15)
    logs = [read_episode(b) for b in find_bags(tmp_path / 'bags')]
    assert len(logs) == 2
    assert logs[0].joint_times[-1] < logs[1].joint_times[0]
    assert all(log.metadata['stop_reason'] == 'service' for log in logs)
    for log in logs:  # the commanded targets (the action labels) are recorded too
        assert log.targets is not None and len(log.targets) >= 5
        steps = np.diff(log.targets[:, 0]) / 0.001  # in publishing order, on the published grid
        assert np.all(steps > 0.5) and np.allclose(steps, np.round(steps), atol=1e-6)
