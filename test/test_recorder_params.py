"""recorder_node configuration: YAML mirrors RecorderConfig, --help needs no ROS, bad values are refused."""
import dataclasses

import numpy as np
import pytest
import yaml

from helpers.processes import assert_help_runs
from rev_ros.nodes.recorder_node import NODE_NAME, RecorderConfig, camera_matrix
from rev_ros.paths import config_path

YAML_PATH = config_path('nodes', 'recorder.yaml')


def yaml_params():
    return yaml.safe_load(YAML_PATH.read_text())[NODE_NAME]['ros__parameters']


def test_yaml_mirrors_dataclass_one_to_one():
    params, defaults = yaml_params(), RecorderConfig()
    assert set(params) == {f.name for f in dataclasses.fields(RecorderConfig)}
    for name, value in params.items():
        default = getattr(defaults, name)
        expected = list(default) if isinstance(default, tuple) else default
        assert value == expected and type(value) is type(expected), name


def test_help_exits_zero_without_ros():
    assert_help_runs('rev_ros.nodes.recorder_node', 'recorder_node', ['flush_period_s', 'start_episode'])


def test_bad_values_are_refused():
    with pytest.raises(ValueError, match='storage'):
        RecorderConfig(storage='rosbag1')
    with pytest.raises(ValueError, match='flush_period_s'):
        RecorderConfig(flush_period_s=0.0)
    with pytest.raises(ValueError, match='camera_pose'):
        RecorderConfig(camera_pose=(1.0, 2.0))


def test_camera_pose_parameter_to_matrix():
    assert camera_matrix(RecorderConfig().camera_pose) is None  # zeros = unknown
    m = camera_matrix((0.1, 0.2, 0.3, 0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)))
    np.testing.assert_allclose(m[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(m[:3, 3], [0.1, 0.2, 0.3])
