"""Every per-task override in config/models/ merges into a valid RevConfig, and the bundled
checkpoint was trained with the pick_place override."""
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
        for key, value in values.items():
            assert getattr(getattr(cfg, section), key) == value, f'{section}.{key}'


def test_bundled_checkpoint_matches_the_pick_place_override():
    saved = json.loads((checkpoint_path('pick_place') / 'config.json').read_text())
    override = yaml.safe_load(config_path('models', 'pick_place.yaml').read_text())
    for section, values in override.items():
        for key, value in values.items():
            assert saved[section][key] == value, f'{section}.{key}'
