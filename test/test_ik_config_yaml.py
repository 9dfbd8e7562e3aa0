"""config/ik_solver.yaml mirrors IkConfig one for one."""
import dataclasses

import pytest

from rev_ros.arm.ik_solver import IkConfig, load_ik_config


def test_yaml_equals_dataclass_defaults():
    assert load_ik_config() == IkConfig()


def test_unknown_key_is_an_error(tmp_path):
    bad = tmp_path / 'ik.yaml'
    bad.write_text('position_weight: 1.0\nwhat_is_this: 3\n')
    with pytest.raises(ValueError, match='what_is_this'):
        load_ik_config(bad)


def test_every_field_is_in_the_yaml():
    import yaml

    from rev_ros.paths import config_path
    keys = set(yaml.safe_load(config_path('ik_solver.yaml').read_text()))
    assert keys == {f.name for f in dataclasses.fields(IkConfig)}
