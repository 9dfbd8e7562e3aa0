"""`rev config dump`: the committed config YAMLs and the parameter tables of docs/NODES.md are
exactly what the dataclasses generate, and each YAML loads back to its dataclass's defaults."""
import argparse
import shutil
from pathlib import Path

import pytest
import yaml

from rev_ros.cli.config import run_dump, stale_files
from rev_ros.cli.config_files import NODES_DOC, describe, generated_files, node_parameters, range_text
from rev_ros.cli.main import main

ROOT = Path(__file__).resolve().parent.parent


def test_committed_files_are_the_dump():
    files = generated_files(ROOT)
    assert NODES_DOC in files and 'config/nodes/policy_node.yaml' in files
    stale = stale_files(ROOT, files)
    assert stale == [], f'run `rev config dump` and commit: {stale} differ from their dataclasses'


def test_check_names_what_differs_and_dump_rewrites_it(tmp_path, capsys):
    (tmp_path / 'docs').mkdir()
    shutil.copy(ROOT / NODES_DOC, tmp_path / NODES_DOC)
    assert run_dump(argparse.Namespace(check=True, root=tmp_path)) == 1  # nothing written yet
    assert run_dump(argparse.Namespace(check=False, root=tmp_path)) == 0
    written = generated_files(tmp_path)
    for path in written:
        assert (tmp_path / path).read_bytes() == (ROOT / path).read_bytes(), path
    (tmp_path / 'config' / 'sim.yaml').write_text('physics_hz: 100.0\n')
    capsys.readouterr()
    assert main(['config', 'dump', '--check', '--root', str(tmp_path)]) == 1
    assert 'config/sim.yaml' in capsys.readouterr().out


def test_yamls_load_back_to_the_defaults():
    """Through the loaders the code uses, so a value the YAML changes in type or value shows."""
    from rev_core.config import RevConfig
    from rev_ros.arm.ik_solver import IkConfig, load_ik_config
    from rev_ros.arm.motion import MotionLimits, load_motion_limits
    from rev_ros.paths import config_path
    from sim_bridge.sim_config import SimConfig, load_sim_config
    assert RevConfig.from_yaml(config_path('models', 'rev.yaml')) == RevConfig()
    assert load_ik_config() == IkConfig()
    assert load_motion_limits() == MotionLimits()
    assert load_sim_config() == SimConfig()
    for params in node_parameters():
        if params.yaml_file:
            values = yaml.safe_load(config_path(params.yaml_file).read_text())[params.node]['ros__parameters']
            defaults = params.config()
            values = {k: tuple(v) if isinstance(getattr(defaults, k), tuple) else v for k, v in values.items()}
            assert params.config(**values) == defaults, params.node  # tuples as declare_from_dataclass gives them


@pytest.mark.parametrize('params', node_parameters(), ids=lambda p: p.node)
def test_descriptions_state_the_declared_ranges(params):
    """Each description says its range as `lo to hi`, the range rclpy enforces."""
    descriptions = describe(params.config)
    wrong = [f'{name}: {range_text(bounds)!r} not in {descriptions.get(name)!r}'
             for name, bounds in params.ranges.items() if range_text(bounds) not in descriptions.get(name, '')]
    assert wrong == []
