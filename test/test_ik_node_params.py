"""ik_node configuration: YAML mirrors IkNodeConfig, --help needs no ROS, the params file loads."""
import dataclasses
import os
import subprocess
import sys
import time

import pytest
import yaml

from helpers.processes import assert_help_runs
from rev_msgs_py.joint_state import build_joint_state
from rev_ros.nodes.ik_node import NODE_NAME, IkNodeConfig, _measured_gripper
from rev_ros.paths import config_path
from rev_ros.arm.servo import ServoConfig

YAML_PATH = config_path('nodes', 'ik_node.yaml')


def _yaml_params():
    with open(YAML_PATH) as f:
        return yaml.safe_load(f)[NODE_NAME]['ros__parameters']


def test_yaml_mirrors_dataclass_one_to_one():
    params = _yaml_params()
    defaults = IkNodeConfig()
    assert set(params) == {f.name for f in dataclasses.fields(IkNodeConfig)}
    for name, value in params.items():
        default = getattr(defaults, name)
        expected = list(default) if isinstance(default, tuple) else default
        assert value == expected, name
        assert type(value) is type(expected), f'{name}: YAML type differs from the default'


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
