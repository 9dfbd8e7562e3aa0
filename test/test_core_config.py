"""RevConfig: validation, derived values, override YAMLs (config/models/rev.yaml itself is generated:
test_config_dump.py)."""
from pathlib import Path

import pytest

from rev_core import config as C

YAML = Path(__file__).resolve().parents[1] / 'config' / 'models' / 'rev.yaml'


def test_dict_round_trip_and_derived_lengths():
    cfg = C.RevConfig.from_dict({'trajectory': {'n1': 10, 'n2': 8}})
    assert cfg.trajectory.n == 9 * 7 + 1 and cfg.trajectory.n_segments == 9
    assert C.RevConfig.from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize('bad', [
    {'trajectory': {'n1': 2}},
    {'global_head': {'width': 130, 'heads': 4}},
    {'diffusion': {'ddim_steps': 200, 'train_steps': 100}},
    {'diffusion': {'prediction': 'velocity'}},
    {'recipe': {'workspace_min': [0, 0, 1], 'workspace_max': [1, 1, 0.5]}},
    {'train': {'betas': [0.9]}},
    {'labels': 'planned'},
    {'encoder': {'nonsense': 1}},
    {'unknown_section': {}},
])
def test_invalid_values_raise(bad):
    with pytest.raises(ValueError):
        C.RevConfig.from_dict(bad)


def test_override_yaml_merges(tmp_path):
    over = tmp_path / 'task.yaml'
    over.write_text('trajectory: {n1: 20}\ntrain: {steps: 5}\n')
    cfg = C.RevConfig.from_yaml(YAML, over)
    assert cfg.trajectory.n1 == 20 and cfg.trajectory.n2 == 9 and cfg.train.steps == 5


def test_rev_core_imports_no_ros_and_no_pybullet():
    import subprocess
    import sys
    code = ('import sys, rev_core, rev_core.policy, rev_core.train, rev_core.metrics\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "pybullet")]\n'
            'assert not bad, bad')
    subprocess.run([sys.executable, '-c', code], check=True, cwd=Path(__file__).resolve().parents[1])
