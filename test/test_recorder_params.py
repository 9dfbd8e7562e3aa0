"""recorder_node configuration: --help needs no ROS, bad values are refused."""
import numpy as np
import pytest

from helpers.processes import assert_help_runs
from rev_ros.nodes.recorder_node import RecorderConfig, camera_matrix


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
