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


DP_SUFFIX = '_dp_concat'  # checkpoints/<task>_dp_concat: the task's dp_concat baseline


def training_override(name: str) -> str:
    """File name of the `--config-overrides` that the checkpoint's last training run names
    (train_info.json), e.g. 'push_commanded.yaml'."""
    run = json.loads((checkpoint_path(name) / 'train_info.json').read_text())['runs'][-1]
    words = run['command'].split()
    return Path(words[words.index('--config-overrides') + 1]).name


@pytest.mark.parametrize('name', BUNDLED)
def test_bundled_checkpoint_matches_the_override_it_was_trained_with(name):
    saved = json.loads((checkpoint_path(name) / 'config.json').read_text())
    override_name = training_override(name)
    task = json.loads((checkpoint_path(name) / 'train_info.json').read_text())['runs'][-1]['task']
    assert override_name.startswith(task)  # a task's own override (push.yaml, push_commanded.yaml)
    override = yaml.safe_load(config_path('models', override_name).read_text())
    for section, values in override.items():
        if not isinstance(values, dict):  # a top-level scalar such as labels
            assert saved.get(section) == values, section
            continue
        for key, value in values.items():
            assert saved[section][key] == value, f'{section}.{key}'


@pytest.mark.parametrize('name', BUNDLED)
def test_bundled_checkpoint_is_the_method_its_name_says(name):
    from rev_core.methods import checkpoint_method
    assert checkpoint_method(checkpoint_path(name)) == ('dp_concat' if name.endswith(DP_SUFFIX) else 'rev')
