"""The helpers of PolicyNodeConfig that validate referring points behave as documented
(config/nodes/policy_node.yaml itself is generated: test_config_dump.py)."""
import numpy as np
import pytest

from rev_ros.nodes.policy_config import PolicyNodeConfig, check_workspace, known_frames


def test_workspace_check():
    cfg = PolicyNodeConfig()
    assert check_workspace(np.array([0.3, 0.0, 0.2]), cfg) == ''
    assert 'outside workspace' in check_workspace(np.array([0.3, 0.0, -0.1]), cfg)
    assert 'outside workspace' in check_workspace(np.array([2.0, 0.0, 2.0]), cfg)
    assert 'from the shoulder' in check_workspace(np.array([0.59, 0.44, 0.5]), cfg)


def test_known_frames_from_parameters():
    cfg = PolicyNodeConfig(extra_frames=['world', 'table'],
                           extra_frame_poses=[0, 0, 0, 0, 0, 0, 1, 0.1, 0.0, -0.02, 0, 0, 0, 1])
    frames = known_frames(cfg)
    assert set(frames) == {'base_link', 'world', 'table'}
    assert np.allclose(frames['table'][:3, 3], [0.1, 0.0, -0.02])
    with pytest.raises(ValueError):
        known_frames(PolicyNodeConfig(extra_frames=['a', 'b']))
