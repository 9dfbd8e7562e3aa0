"""ik_node configuration: --help needs no ROS, the params file loads, live parameters apply."""
import dataclasses
import os
import subprocess
import sys
import time

import pytest

from helpers.processes import assert_help_runs
from rev_msgs_py.joint_state import build_joint_state
from rev_ros.nodes.ik_node import IkNodeConfig, _measured_gripper
from rev_ros.paths import config_path
from rev_ros.arm.servo import ServoConfig

YAML_PATH = config_path('nodes', 'ik_node.yaml')


def test_servo_config_follows_node_config():
    cfg = dataclasses.replace(IkNodeConfig(), rate_hz=100.0, workspace_max=(0.5, 0.5, 0.5))
    servo_cfg = cfg.servo_config()
    assert isinstance(servo_cfg, ServoConfig)
    assert servo_cfg.dt == pytest.approx(0.01)
    assert servo_cfg.workspace_max == (0.5, 0.5, 0.5)


def test_help_exits_zero_without_ros():
    assert_help_runs('rev_ros.nodes.ik_node', 'ik_node', ['target_timeout_s', 'joint_ctrl_single'])


@pytest.mark.ros
def test_params_file_loads_and_node_stays_up():
    ns = f'/ik_params_{os.getpid()}'
    proc = subprocess.Popen(
        [sys.executable, '-m', 'rev_ros.nodes.ik_node', '--ros-args', '--params-file', str(YAML_PATH),
         '-p', f'joint_states_topic:={ns}/joint_states', '-p', f'command_topic:={ns}/cmd'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 30.0
        line = ''
        while 'waiting for' not in line:
            line = proc.stdout.readline()
            assert line or proc.poll() is None, 'ik_node exited'
            assert time.monotonic() < deadline, 'ik_node did not start'
        assert proc.poll() is None
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_measured_gripper_from_gripper_or_fingers():
    def gripper(names, values):
        return _measured_gripper(build_joint_state(names, values))

    assert gripper(['joint1', 'gripper'], [0.0, 0.05]) == pytest.approx(0.05)
    assert gripper(['joint7', 'joint8'], [0.01, 0.02]) == pytest.approx(0.03)
    assert gripper(['joint1'], [0.0]) == 0.0
    assert gripper(['gripper'], [0.5]) == pytest.approx(0.08)


@pytest.mark.ros
def test_live_parameters_change_behaviour_and_read_only_are_refused():
    """`ros2 param set` (the SetParameters service): a smaller workspace rejects a target that was
    fine, an inconsistent box is refused with a reason, rate_hz is read-only."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState

    from helpers.processes import stop_processes
    from rev_msgs_py import qos
    from rev_msgs_py.status import status_values
    from rev_ros.arm import robot
    from rev_ros.arm.kinematics import PiperKinematics

    ns = f'/ik_live_{os.getpid()}'
    proc = subprocess.Popen([sys.executable, '-m', 'rev_ros.nodes.ik_node', '--ros-args', '-r', f'__ns:={ns}'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('ik_live_client', context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    statuses, messages = [], []

    def on_status(msg):
        statuses.append(status_values(msg).get('status'))
        messages.append(msg.message)

    node.create_subscription(DiagnosticStatus, f'{ns}/rev/ik_status', on_status, qos.LATCHED)
    states = node.create_publisher(JointState, f'{ns}/joint_states', qos.STATE)
    targets = node.create_publisher(PoseStamped, f'{ns}/rev/target_pose', qos.COMMANDS)
    client = node.create_client(SetParameters, f'{ns}/ik_node/set_parameters')
    home = PiperKinematics().fk(robot.HOME_Q).position

    def spin(seconds, target=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            states.publish(build_joint_state(list(robot.ARM_JOINTS) + ['gripper'], list(robot.HOME_Q) + [0.08]))
            if target is not None:
                msg = PoseStamped()
                msg.header.frame_id = 'base_link'
                msg.header.stamp = node.get_clock().now().to_msg()
                msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in target)
                msg.pose.orientation.w = 1.0
                targets.publish(msg)
            executor.spin_once(timeout_sec=0.01)

    def set_param(name, value):
        kind = ParameterType.PARAMETER_DOUBLE_ARRAY if isinstance(value, list) else ParameterType.PARAMETER_DOUBLE
        pv = ParameterValue(type=kind)
        if isinstance(value, list):
            pv.double_array_value = value
        else:
            pv.double_value = value
        future = client.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        return future.result().results[0]

    try:
        end = time.monotonic() + 60
        while not client.service_is_ready():
            assert time.monotonic() < end and proc.poll() is None, 'ik_node did not come up'
            spin(0.1)
        spin(1.0, target=home)
        assert 'out_of_workspace' not in statuses[-3:]
        assert not any('tracking error' in m for m in messages[-3:])
        # the measured joints stay at home (this fake arm never moves): the status must say so
        spin(1.0, target=home + [0.0, 0.0, 0.08])
        assert any('tracking error' in m for m in messages[-5:]), messages[-5:]
        refused = set_param('workspace_min', [0.8, 0.0, 0.0])   # x above workspace_max's 0.7
        assert not refused.successful and 'must be below' in refused.reason
        assert not set_param('rate_hz', 50.0).successful          # read-only: needs a restart
        accepted = set_param('workspace_max', [float(home[0]) - 0.05, 0.7, 0.75])
        assert accepted.successful, accepted.reason
        statuses.clear()
        # the arm stood still 8 cm below the command: ik_node ramps it back (resyncing), then says
        # out_of_workspace (it rejects those targets meanwhile, too)
        end = time.monotonic() + 10.0
        while 'out_of_workspace' not in statuses and time.monotonic() < end:
            spin(0.2, target=home)
        assert 'out_of_workspace' in statuses, statuses
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        stop_processes(proc)
    out = proc.stdout.read()
    assert 'Traceback' not in out
    assert 'the arm has stood still' in out, 'the resync of an arm that does not follow was not logged'
