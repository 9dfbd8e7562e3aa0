"""Every per-task override in config/models/ merges into a valid RevConfig, and each bundled
checkpoint was trained with its task's override."""
import json
from pathlib import Path

import pytest
import yaml

from rev_core.config import RevConfig
from rev_ros.paths import checkpoint_path, config_path

OVERRIDES = sorted(p for p in config_path('models').glob('*.yaml') if p.name != 'rev.yaml')


@pytest.mark.parametrize('override', OVERRIDES, ids=lambda p: p.name)
def test_override_merges_into_a_valid_config(override: Path):
    cfg = RevConfig.from_yaml(config_path('models', 'rev.yaml'), override)
    for section, values in (yaml.safe_load(override.read_text()) or {}).items():
        if not isinstance(values, dict):  # a top-level scalar such as labels
            assert getattr(cfg, section) == values, section
            continue
        for key, value in values.items():
            assert getattr(getattr(cfg, section), key) == value, f'{section}.{key}'


BUNDLED = sorted(p.parent.name for p in checkpoint_path().glob('*/config.json'))


def test_pick_place_checkpoint_is_bundled():
    assert 'pick_place' in BUNDLED


@pytest.mark.parametrize('task', BUNDLED)
def test_bundled_checkpoint_matches_its_task_override(task):
    saved = json.loads((checkpoint_path(task) / 'config.json').read_text())
    override = yaml.safe_load(config_path('models', f'{task}.yaml').read_text())
    for section, values in override.items():
        if not isinstance(values, dict):  # a top-level scalar such as labels
            assert saved.get(section) == values, section
            continue
        for key, value in values.items():
            assert saved[section][key] == value, f'{section}.{key}'
