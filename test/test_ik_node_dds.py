"""ik_node over real DDS, with the test process as a perfect-tracking robot (commands loop back).

The test publishes /joint_states from the commands it receives on joint_ctrl_single, streams a
10 cm square of tcp targets at 30 Hz, then stops the stream and checks the stale-target stop.
Topics are namespaced per test run so parallel runs do not mix.
"""
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from helpers.processes import stop_processes
from rev_msgs_py import qos, topics
from rev_msgs_py.geometry import pose_to_pose_stamped
from rev_msgs_py.joint_state import build_joint_state, joint_positions
from rev_msgs_py.status import status_values
from rev_ros.arm import robot
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.nodes.ik_node import COMMAND_NAMES

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TARGET_HZ = 30.0
SQUARE_SIDE_M = 0.10
SQUARE_CENTRE = np.array([0.25, 0.0, 0.2])
SQUARE_PERIOD_S = 6.0  # one lap: 0.4 m in 6 s = 6.7 cm/s
SETTLE_S = 1.5
STARTUP_TIMEOUT_S = 30.0
STATE_NAMES = list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT]


def square_corners():
    h = SQUARE_SIDE_M / 2
    offsets = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]])
    return SQUARE_CENTRE + offsets


def square_point(t: float) -> np.ndarray:
    """Point (3,) m on the square path at time t s (constant speed, starts at corner 0)."""
    corners = square_corners()
    s = (t / SQUARE_PERIOD_S % 1.0) * 4.0
    k = int(s)
    return corners[k] + (s - k) * (corners[(k + 1) % 4] - corners[k])


def distance_to_square(p) -> float:
    """Distance (m) of a point (3,) to the square's four edges."""
    corners = square_corners()
    best = np.inf
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        u = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(a + u * (b - a) - p)))
    return best


class LoopbackRobot:
    """Test-side node: feeds /joint_states from the received commands and streams targets."""

    def __init__(self, ns: str):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('ik_loopback_robot', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.states = self.node.create_publisher(JointState, f'{ns}/{topics.JOINT_STATES}', qos.STATE)
        self.targets = self.node.create_publisher(PoseStamped, f'{ns}/{topics.TARGET_POSE}', qos.COMMANDS)
        self.gripper = self.node.create_publisher(Float64, f'{ns}/{topics.GRIPPER_CMD}', qos.COMMANDS)
        self.node.create_subscription(JointState, f'{ns}/{topics.JOINT_CTRL_SINGLE}',
                                      self.on_command, qos.COMMANDS)
        self.node.create_subscription(DiagnosticStatus, f'{ns}/{topics.IK_STATUS}', self.on_status,
                                      qos.LATCHED)
        self.q = robot.HOME_Q.copy()
        self.commands = []  # (receive time s, positions (7,))
        self.statuses = []  # (receive time s, status code)

    def on_command(self, msg: JointState) -> None:
        assert list(msg.name) == COMMAND_NAMES and len(msg.position) == 7
        self.q = joint_positions(msg, robot.ARM_JOINTS)
        self.commands.append((time.monotonic(), np.asarray(msg.position)))
        self.publish_state(msg.position[6])

    def on_status(self, msg: DiagnosticStatus) -> None:
        self.statuses.append((time.monotonic(), status_values(msg)['status']))

    def publish_state(self, gripper: float = 0.0) -> None:
        self.states.publish(build_joint_state(STATE_NAMES, np.append(self.q, gripper)))

    def spin_for(self, seconds: float, every=None, period: float = 1.0 / TARGET_HZ) -> None:
        """Spin for `seconds`, calling every(t) each `period` s (t from the start of the call)."""
        start = time.monotonic()
        next_call = start
        while (now := time.monotonic()) < start + seconds:
            if every is not None and now >= next_call:
                every(now - start)
                next_call += period
            self.executor.spin_once(timeout_sec=0.002)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _ik_node_args(ns: str) -> list:
    """--ros-args parameters putting every ik_node topic under namespace ns."""
    names = {'target_topic': topics.TARGET_POSE, 'gripper_topic': topics.GRIPPER_CMD,
             'joint_states_topic': topics.JOINT_STATES, 'command_topic': topics.JOINT_CTRL_SINGLE,
             'status_topic': topics.IK_STATUS}
    return sum((['-p', f'{key}:={ns}/{topic}'] for key, topic in names.items()), [])


@pytest.fixture
def system():
    ns = f'/ik_test_{os.getpid()}'
    proc = subprocess.Popen([sys.executable, '-m', 'rev_ros.nodes.ik_node', '--ros-args', *_ik_node_args(ns)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    robot_side = LoopbackRobot(ns)
    try:
        yield robot_side, proc
    finally:
        robot_side.close()
        stop_processes(proc)


def _wait_for_commands(robot_side, proc):
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    robot_side.spin_for(0.5)
    assert not robot_side.commands, 'ik_node must publish nothing before the first joint state'
    while not robot_side.commands:
        assert proc.poll() is None, proc.stdout.read().decode(errors='replace')
        assert time.monotonic() < deadline, 'ik_node never published a command'
        robot_side.publish_state()
        robot_side.spin_for(0.05)


def test_square_tracking_and_stale_stop(system):
    robot_side, proc = system
    kin = PiperKinematics()
    quat = kin.fk(robot.HOME_Q).quaternion_xyzw
    _wait_for_commands(robot_side, proc)

    def send(t):
        robot_side.targets.publish(pose_to_pose_stamped(square_point(t), quat))

    robot_side.gripper.publish(Float64(data=0.05))
    robot_side.spin_for(SETTLE_S, every=lambda t: send(0.0))  # approach the first corner
    lap_start = time.monotonic()
    robot_side.spin_for(SQUARE_PERIOD_S, every=send)
    stop_time = time.monotonic()
    robot_side.spin_for(2.0)

    times = np.array([t for t, _ in robot_side.commands])
    q7 = np.array([c for _, c in robot_side.commands])
    lap = (times > lap_start + 0.3) & (times < stop_time)
    errors = [distance_to_square(kin.fk(q[:6]).position) for q in q7[lap]]
    rate = np.sum(lap) / (stop_time - lap_start - 0.3)
    print(f'square: mean path error {1000 * np.mean(errors):.2f} mm, max {1000 * np.max(errors):.2f} mm,'
          f' command rate {rate:.1f} Hz')
    assert len(errors) > 0.5 * SQUARE_PERIOD_S * 200 * 0.5, 'too few commands during the lap'
    assert np.mean(errors) < 0.005, f'mean path error {1000 * np.mean(errors):.1f} mm'
    assert np.all(np.isclose(q7[lap, 6], 0.05))

    # stale target: the commanded joints come to rest within 1 s and stay there
    after = times > stop_time + 1.0
    q_after = q7[after, :6]
    assert len(q_after) > 100
    assert np.ptp(q_after, axis=0).max() < 1e-6, 'arm still moving 1 s after the stream stopped'
    codes = [s for t, s in robot_side.statuses if t > stop_time]
    assert 'stale_target_stopping' in codes and codes[-1] == 'holding'

    # the first target after the stale stop, stamped 0.5 s before it is sent (as one that waited
    # in a stalled receiver would be): the log says how long none came and how old it was
    late = pose_to_pose_stamped(square_point(0.0), quat)
    sent = robot_side.node.get_clock().now().nanoseconds * 1e-9
    late.header.stamp.sec, late.header.stamp.nanosec = int(sent - 0.5), int(((sent - 0.5) % 1.0) * 1e9)
    robot_side.targets.publish(late)
    robot_side.spin_for(0.5)
    proc.send_signal(signal.SIGINT)
    log = proc.communicate(timeout=30)[0].decode(errors='replace')
    said = re.search(r'targets again after a stale stop: none arrived for ([0-9.]+) s; '
                     r'the first one back was stamped (\d+) ms before it arrived; '
                     r'joint states meanwhile at most (\d+) ms apart', log)
    assert said, log[-2000:]
    assert float(said.group(1)) > 1.9 and 480 <= int(said.group(2)) <= 700, said.group(0)  # 2 s without targets
    assert int(said.group(3)) < 500, said.group(0)  # the loopback arm answered every command meanwhile


def test_bad_targets_are_rejected_without_crashing(system):
    robot_side, proc = system
    _wait_for_commands(robot_side, proc)
    bad = pose_to_pose_stamped([0.3, 0.0, 0.2], [0, 0, 0, 1])
    bad.pose.position.y = float('nan')
    wrong_frame = pose_to_pose_stamped([0.3, 0.0, 0.2], [0, 0, 0, 1], frame_id='world')
    outside = pose_to_pose_stamped([0.3, 0.0, -0.3], [0, 0, 0, 1])
    for msg, code in ((bad, 'invalid_input'), (wrong_frame, 'invalid_input'),
                      (outside, 'out_of_workspace')):
        robot_side.statuses.clear()
        robot_side.targets.publish(msg)
        robot_side.gripper.publish(Float64(data=float('inf')))
        robot_side.spin_for(0.3)
        assert code in [s for _, s in robot_side.statuses]
    assert proc.poll() is None
    q = np.array([c for _, c in robot_side.commands[-50:]])
    np.testing.assert_allclose(q[:, :6], np.tile(robot.HOME_Q, (len(q), 1)), atol=1e-9)


# ---- against the PyBullet sim bridge --------------------------------------------------------------
SIM_TOPICS = ('joint_ctrl_topic', 'joint_states_topic', 'joint_states_single_topic', 'end_pose_topic',
              'color_topic', 'depth_topic', 'camera_info_topic', 'task_status_topic', 'clock_topic',
              'reset_service')


class SimObserver:
    """Test-side node: streams targets to ik_node and records the sim's /joint_states."""

    def __init__(self, ns: str):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('ik_sim_observer', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.targets = self.node.create_publisher(PoseStamped, f'{ns}/{topics.TARGET_POSE}', qos.COMMANDS)
        self.node.create_subscription(JointState, f'{ns}/{topics.JOINT_STATES}', self.on_state, qos.STATE)
        self.states = []  # (receive time s, q (6,), qd (6,))

    def on_state(self, msg: JointState) -> None:
        self.states.append((time.monotonic(), joint_positions(msg, robot.ARM_JOINTS),
                            np.asarray(msg.velocity[:6]) if msg.velocity else np.zeros(6)))

    spin_for = LoopbackRobot.spin_for
    close = LoopbackRobot.close


def _sim_bridge_args(ns: str):
    pytest.importorskip('sim_bridge.node')
    from sim_bridge.bridge_config import SimBridgeConfig
    defaults = SimBridgeConfig()
    args = ['-p', 'camera_hz:=1.0', '-p', 'camera_width:=32', '-p', 'camera_height:=32',
            '-p', 'publish_depth:=false']
    for name in SIM_TOPICS:
        value = getattr(defaults, name)
        args += ['-p', f'{name}:={ns}{"" if value.startswith("/") else "/"}{value}']
    return args


@pytest.fixture
def sim_system():
    ns = f'/ik_sim_{os.getpid()}'
    sim_args = _sim_bridge_args(ns)
    procs = [subprocess.Popen([sys.executable, '-m', 'sim_bridge.node', '--ros-args', *sim_args],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT),
             subprocess.Popen([sys.executable, '-m', 'rev_ros.nodes.ik_node', '--ros-args',
                               *_ik_node_args(ns)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT)]
    observer = SimObserver(ns)
    try:
        yield observer, procs
    finally:
        observer.close()
        stop_processes(*procs)


def test_square_tracking_in_simulation(sim_system):
    observer, procs = sim_system
    kin = PiperKinematics()
    quat = kin.fk(robot.HOME_Q).quaternion_xyzw
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while not observer.states:
        for proc in procs:
            assert proc.poll() is None, proc.stdout.read().decode(errors='replace')
        assert time.monotonic() < deadline, 'no /joint_states from sim_bridge_node'
        observer.spin_for(0.1)

    def send(t):
        observer.targets.publish(pose_to_pose_stamped(square_point(t), quat))

    observer.spin_for(3.0, every=lambda t: send(0.0))  # approach the first corner from the start pose
    deadline = time.monotonic() + STARTUP_TIMEOUT_S  # a slow start (a loaded machine): until it is there
    while (np.linalg.norm(kin.fk(observer.states[-1][1]).position - square_point(0.0)) > 0.002
           and time.monotonic() < deadline):
        observer.spin_for(0.2, every=lambda t: send(0.0))
    lap_start = time.monotonic()
    observer.spin_for(SQUARE_PERIOD_S, every=send)
    stop_time = time.monotonic()
    observer.spin_for(2.5)

    times = np.array([s[0] for s in observer.states])
    q = np.array([s[1] for s in observer.states])
    qd = np.array([s[2] for s in observer.states])
    lap = (times > lap_start + 0.3) & (times < stop_time)
    errors = [distance_to_square(kin.fk(x).position) for x in q[lap]]
    print(f'sim square: mean path error {1000 * np.mean(errors):.2f} mm, '
          f'max {1000 * np.max(errors):.2f} mm, {np.sum(lap)} joint states')
    assert np.sum(lap) > 100, 'too few joint states during the lap'
    assert np.mean(errors) < 0.005, f'mean path error {1000 * np.mean(errors):.1f} mm'
    after = times > stop_time + 1.2
    assert np.sum(after) > 50
    assert np.abs(qd[after]).max() < 0.02, 'joints still moving 1.2 s after the stream stopped'
    assert np.ptp(q[after], axis=0).max() < 0.005
