"""sim_bridge_node as a ROS user drives it (issue 13), over real DDS: a namespace moves every topic
and service, `ros2 param set` (the SetParameters service) changes the camera rate live, refuses
read-only and out-of-range values with a reason, and /robot_description is latched."""
import importlib.util
import os
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from helpers.processes import stop_processes  # noqa: E402
from rev_msgs_py import qos  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
NS = f'/conv_{os.getpid()}'


@pytest.fixture(scope='module')
def bridge():
    proc = subprocess.Popen(
        [sys.executable, '-m', 'sim_bridge.node', '--ros-args', '-r', f'__ns:={NS}', '-p', 'task:=lift',
         '-p', 'camera_hz:=20.0', '-p', 'joint_state_hz:=50.0'],
        env=dict(os.environ), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('test_conventions_client', context=context)
    yield proc, node
    node.destroy_node()
    rclpy.shutdown(context=context)
    stop_processes(proc)


def spin_until(node, predicate, timeout_s):
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    end = time.monotonic() + timeout_s
    try:
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            if predicate():
                return True
        return False
    finally:
        executor.remove_node(node)


def set_parameter(node, name, value, kind):
    client = node.create_client(SetParameters, f'{NS}/sim_bridge_node/set_parameters')
    assert spin_until(node, client.service_is_ready, 60.0)
    pv = ParameterValue(type=kind)
    if kind == ParameterType.PARAMETER_DOUBLE:
        pv.double_value = value
    else:
        pv.string_value = value
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
    assert spin_until(node, future.done, 10.0)
    node.destroy_client(client)
    return future.result().results[0]


def image_rate(node, images, seconds=3.0):
    start = len(images)
    t0 = time.monotonic()
    spin_until(node, lambda: False, seconds)
    return (len(images) - start) / (time.monotonic() - t0)


def test_namespace_latched_description_and_live_camera_rate(bridge):
    proc, node = bridge
    images, root_images, descriptions = [], [], []
    node.create_subscription(Image, f'{NS}/camera/color/image_raw', images.append, qos.SENSOR_DATA)
    node.create_subscription(Image, '/camera/color/image_raw', root_images.append, qos.SENSOR_DATA)
    node.create_subscription(String, f'{NS}/robot_description', descriptions.append, qos.LATCHED)
    assert spin_until(node, lambda: len(images) > 5 and descriptions, 90.0), 'no images/description'
    assert '<robot' in descriptions[0].data and 'joint6' in descriptions[0].data
    reset = node.create_client(Trigger, f'{NS}/sim/reset')
    assert spin_until(node, reset.service_is_ready, 10.0), 'reset service not in the namespace'
    before = image_rate(node, images)
    result = set_parameter(node, 'camera_hz', 4.0, ParameterType.PARAMETER_DOUBLE)
    assert result.successful, result.reason
    spin_until(node, lambda: False, 0.5)
    after = image_rate(node, images)
    assert before > 10.0 and after < 6.0, (before, after)
    assert root_images == []   # nothing leaks to the root namespace


def test_read_only_and_out_of_range_are_refused(bridge):
    _proc, node = bridge
    topic = set_parameter(node, 'color_topic', 'elsewhere', ParameterType.PARAMETER_STRING)
    assert not topic.successful and 'read-only' in topic.reason.lower()
    rate = set_parameter(node, 'camera_hz', 1000.0, ParameterType.PARAMETER_DOUBLE)
    assert not rate.successful
    task = set_parameter(node, 'task', 'no_such_task', ParameterType.PARAMETER_STRING)
    assert not task.successful and 'unknown task' in task.reason


def test_says_once_that_tf_is_off_without_tf2_msgs(bridge):
    proc, _node = bridge
    if importlib.util.find_spec('tf2_msgs') is not None:
        pytest.skip('tf2_msgs is importable: TF is on')
    stop_processes(proc)
    log = proc.stdout.read()
    assert log.count('TF is off') == 1, log[-2000:]
    assert 'Traceback' not in log
