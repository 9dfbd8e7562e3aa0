"""sim_bridge_node over real DDS: bad commands are rejected/clamped, good ones followed, topics flow."""
import os
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from sensor_msgs.msg import Image, JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from helpers.processes import stop_processes  # noqa: E402
from rev_msgs_py import qos  # noqa: E402
from sim_bridge.world import SimWorld  # noqa: E402
from sim_bridge.tasks import load_task  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
TOL = 2e-3  # rad / m beyond a limit that counts as leaving it


@pytest.fixture(scope='module')
def limits():
    world = SimWorld(load_task('lift'))
    lo, hi = world.lower.copy(), world.upper.copy()
    world.close()
    return np.append(lo, 0.0), np.append(hi, 0.08)


@pytest.fixture(scope='module')
def bridge():
    proc = subprocess.Popen(
        [sys.executable, '-m', 'sim_bridge.node', '--ros-args', '-p', 'task:=lift', '-p', 'camera_hz:=10.0',
         '-p', 'joint_state_hz:=100.0'],
        env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    node = rclpy.create_node('test_sim_bridge_client')
    yield proc, node
    node.destroy_node()
    rclpy.try_shutdown()
    stop_processes(proc)


class Collector:
    def __init__(self, node):
        self.joints, self.images = [], []
        node.create_subscription(JointState, '/joint_states', self.joints.append, qos.STATE)
        node.create_subscription(Image, '/camera/color/image_raw', self.images.append, qos.SENSOR_DATA)


def spin_until(node, predicate, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if predicate():
            return True
    return False


def command(positions, names=None):
    msg = JointState()
    msg.position = [float(v) for v in positions]
    msg.name = list(names or [])
    return msg


def test_bridge_rejects_bad_commands_and_follows_good(bridge, limits):
    proc, node = bridge
    got = Collector(node)
    pub = node.create_publisher(JointState, 'joint_ctrl_single', qos.COMMANDS)
    assert spin_until(node, lambda: len(got.joints) > 5 and got.images, 40.0), 'no joint states / images'
    assert list(got.joints[-1].name) == ['joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6', 'gripper']
    image = got.images[-1]
    assert (image.width, image.height, image.encoding) == (128, 128, 'rgb8')
    assert spin_until(node, lambda: pub.get_subscription_count() > 0, 10.0)
    home = np.array(got.joints[-1].position)
    bad = [command([0.1, 0.2, 0.3]), command([np.nan] * 7), command([0.0, 1.2, -1.2, 0.0, np.inf, 0.0, 0.04]),
           command([9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 0.5])]
    for msg in bad:
        pub.publish(msg)
        spin_until(node, lambda: False, 0.3)
    goal = home.copy()
    goal[0], goal[6] = 0.3, 0.02
    n_before = len(got.joints)
    for w in np.linspace(0.0, 1.0, 30):  # a ramp from the start pose, as a command source sends it
        pub.publish(command(home + w * (goal - home)))
        spin_until(node, lambda: False, 0.02)
    followed = spin_until(node, lambda: abs(got.joints[-1].position[0] - 0.3) < 0.01
                          and abs(got.joints[-1].position[6] - 0.02) < 0.003, 10.0)
    assert proc.poll() is None, 'bridge died'
    assert followed, f'good command not followed: {got.joints[-1].position}'
    assert len(got.joints) > n_before + 10, 'joint states stopped'
    lo, hi = limits
    for msg in got.joints:
        q = np.array(msg.position)
        assert np.all(q >= lo - TOL) and np.all(q <= hi + TOL), f'left limits: {q}'


def test_bridge_reset_service(bridge):
    proc, node = bridge
    client = node.create_client(Trigger, '/sim/reset')
    assert client.wait_for_service(timeout_sec=20.0)
    future = client.call_async(Trigger.Request())
    assert spin_until(node, future.done, 20.0)
    assert future.result().success, future.result().message
    got = Collector(node)
    assert spin_until(node, lambda: len(got.joints) > 2, 10.0)
    assert abs(got.joints[-1].position[0]) < 0.02  # back at home (joint1 = 0)
    home = np.array(got.joints[-1].position)
    # a command source still holding a pose 0.3 rad away must not swing the reset arm back there
    pub = node.create_publisher(JointState, 'joint_ctrl_single', qos.COMMANDS)
    assert spin_until(node, lambda: pub.get_subscription_count() > 0, 10.0)
    away = home.copy()
    away[0] = 0.3
    for _ in range(40):
        pub.publish(command(away))
        spin_until(node, lambda: False, 0.025)
    assert max(abs(m.position[0]) for m in got.joints) < 0.02, 'the arm left its reset pose for a far command'
    for w in np.linspace(0.0, 1.0, 30):  # ramping from the reset pose is followed
        pub.publish(command(home + w * (away - home)))
        spin_until(node, lambda: False, 0.02)
    assert spin_until(node, lambda: abs(got.joints[-1].position[0] - 0.3) < 0.01, 10.0), got.joints[-1].position
    assert proc.poll() is None


def _set_double(node, name: str, value: float) -> bool:
    """Set the bridge's parameter `name` to `value` live, as `ros2 param set` does; True if taken."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    client = node.create_client(SetParameters, '/sim_bridge_node/set_parameters')
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)))]))
    ok = spin_until(node, future.done, 10.0) and future.result().results[0].successful
    node.destroy_client(client)
    return ok


def _counted_after(node, times, seconds=2.0) -> int:
    """How many of `times` (appended by a subscription) fall in `seconds` starting 0.3 s from now."""
    t0 = time.monotonic() + 0.3  # past a change just made
    spin_until(node, lambda: False, seconds + 0.3)
    return sum(1 for t in times if t >= t0)


def test_end_pose_hz_thins_out_end_pose_alone_live(bridge):
    """end_pose at joint_state_hz by default; `end_pose_hz:=25` (set live, as `ros2 param set`
    does) sends it with every 4th joint state of the 100 Hz bridge, joint states unchanged."""
    from geometry_msgs.msg import Pose
    proc, node = bridge
    joints, poses = [], []
    node.create_subscription(JointState, '/joint_states', lambda m: joints.append(time.monotonic()), qos.STATE)
    node.create_subscription(Pose, '/end_pose', lambda m: poses.append(time.monotonic()), qos.STATE)

    def ratio():
        assert spin_until(node, lambda: len(poses) > 2 and len(joints) > 2, 10.0)
        t0 = time.monotonic() + 0.3  # past the change
        spin_until(node, lambda: False, 2.3)
        window = lambda ts: sum(1 for t in ts if t >= t0)  # noqa: E731
        return window(joints) / max(window(poses), 1)
    assert ratio() == pytest.approx(1.0, abs=0.1)
    assert _set_double(node, 'end_pose_hz', 25.0)
    try:
        assert ratio() == pytest.approx(4.0, abs=0.4)
    finally:
        _set_double(node, 'end_pose_hz', 0.0)
    assert proc.poll() is None


def test_joint_state_hz_set_live_retimes_the_tick_loop(bridge):
    """The joint states come from the bridge's tick loop (not an executor timer): a live
    `joint_state_hz:=50` on the 100 Hz bridge halves their rate."""
    proc, node = bridge
    joints = []
    node.create_subscription(JointState, '/joint_states', lambda m: joints.append(time.monotonic()), qos.STATE)
    assert spin_until(node, lambda: len(joints) > 2, 10.0)
    before = _counted_after(node, joints) / 2.0
    assert _set_double(node, 'joint_state_hz', 50.0)
    try:
        after = _counted_after(node, joints) / 2.0
    finally:
        _set_double(node, 'joint_state_hz', 100.0)
    assert before > 70 and before / after == pytest.approx(2.0, abs=0.3), (before, after)
    assert proc.poll() is None


def test_help_exits_without_ros():
    out = subprocess.run([sys.executable, '-m', 'sim_bridge.node', '--help'], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and 'joint_ctrl_single' in out.stdout and 'camera_hz' in out.stdout


def test_realsense_like_camera_streams():
    """640 x 480 colour as rgb8 and png CompressedImage on <topic>/compressed, 16UC1 mm depth and
    a camera_info of that size, rendered by the child process; the centre square fitted to
    128 px matches the default square render of the same scene."""
    from sensor_msgs.msg import CameraInfo, CompressedImage

    from rev_core.frame_fit import fit_images
    from rev_msgs_py.camera_info import camera_info_to_intrinsics
    from rev_msgs_py.image import compressed_to_rgb, depth_to_metres, image_to_numpy, to_rgb
    ns = '/realsense_like'
    proc = subprocess.Popen(
        [sys.executable, '-m', 'sim_bridge.node', '--ros-args', '-r', f'__ns:={ns}', '-p', 'task:=pick_place',
         '-p', 'seed:=4', '-p', 'camera_hz:=5.0', '-p', 'camera_width:=640', '-p', 'camera_height:=480',
         '-p', 'color_compression:=png', '-p', 'depth_encoding:=16UC1', '-p', 'render_process:=true'],
        env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('realsense_like_client', context=context)
    got = {}
    for msg_type, topic in ((Image, 'camera/color/image_raw'), (CompressedImage, 'camera/color/image_raw/compressed'),
                            (Image, 'camera/depth/image_raw'), (CameraInfo, 'camera/color/camera_info')):
        node.create_subscription(msg_type, f'{ns}/{topic}', lambda m, t=topic: got.__setitem__(t, m), qos.SENSOR_DATA)
    try:
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        end = time.monotonic() + 60.0
        while len(got) < 4 and time.monotonic() < end and proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        assert len(got) == 4, f'only {sorted(got)} arrived'
        compressed = got['camera/color/image_raw/compressed']
        assert compressed.format == 'rgb8; png compressed bgr8'
        rgb = compressed_to_rgb(compressed.format, compressed.data)
        assert rgb.shape == (480, 640, 3)
        assert to_rgb(got['camera/color/image_raw']).shape == (480, 640, 3)
        depth_msg = got['camera/depth/image_raw']
        assert (depth_msg.encoding, depth_msg.width, depth_msg.height) == ('16UC1', 640, 480)
        depth = depth_to_metres(image_to_numpy(depth_msg), '16UC1')
        assert 0.5 < np.nanmedian(depth) < 1.2  # the table, about 0.9 m below the camera
        k, width, height, _ = camera_info_to_intrinsics(got['camera/color/camera_info'])
        assert (width, height) == (640, 480) and k[0, 2] == 319.5 and k[1, 2] == 239.5
        square = SimWorld(load_task('pick_place'))
        square.reset(4)
        native = square.render()[0].astype(int)
        square.close()
        fitted = fit_images(rgb[None], 128)[0].permute(1, 2, 0).numpy().astype(int)
        assert np.abs(fitted - native).mean() < 3.0, np.abs(fitted - native).mean()
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        stop_processes(proc)
    assert 'Traceback' not in proc.stdout.read()
