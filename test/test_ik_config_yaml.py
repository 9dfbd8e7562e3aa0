"""load_ik_config refuses unknown keys (config/ik_solver.yaml itself is generated: test_config_dump.py)."""
import pytest

from rev_ros.arm.ik_solver import load_ik_config


def test_unknown_key_is_an_error(tmp_path):
    bad = tmp_path / 'ik.yaml'
    bad.write_text('position_weight: 1.0\nwhat_is_this: 3\n')
    with pytest.raises(ValueError, match='what_is_this'):
        load_ik_config(bad)
