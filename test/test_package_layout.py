"""The folder layout tells the architecture: no loose modules in rev_ros/ besides the
allowed few, no module imports the command-line layer (rev_ros.cli) except the CLI itself, and
the lower layers (rev_core, rev_msgs_py, rev_runtime, sim_bridge) import none above them."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ('rev_core', 'rev_msgs_py', 'rev_runtime', 'sim_bridge', 'rev_ros')
LOOSE_ALLOWED = {'__init__.py', 'paths.py'}

pytestmark = pytest.mark.linter


def imported_modules(path: Path):
    """Absolute names imported by one source file (relative imports resolved)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = '.'.join(path.relative_to(ROOT).with_suffix('').parts[:-1])
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit('.', node.level - 1)[0] if node.level > 1 else package
                yield f'{base}.{node.module}' if node.module else base
            else:
                yield node.module


def test_rev_ros_has_no_loose_modules():
    loose = sorted(p.name for p in (ROOT / 'rev_ros').glob('*.py') if p.name not in LOOSE_ALLOWED)
    assert loose == [], f'modules lying loose in rev_ros/: {loose}'


def test_nothing_outside_the_cli_imports_the_cli():
    offenders = []
    for package in PACKAGES:
        for path in (ROOT / package).rglob('*.py'):
            if path.is_relative_to(ROOT / 'rev_ros' / 'cli'):
                continue
            for name in imported_modules(path):
                if name == 'rev_ros.cli' or name.startswith('rev_ros.cli.'):
                    offenders.append(f'{path.relative_to(ROOT)} imports {name}')
    assert offenders == []


def test_lower_layers_do_not_import_upper_ones():
    """rev_core, rev_msgs_py and rev_runtime import no project layer above them (the wire layer not
    even the runtime: no executors, no spinning); sim_bridge not rev_ros."""
    forbidden = {'rev_core': ('rev_ros', 'sim_bridge', 'rev_msgs_py', 'rev_runtime', 'rclpy', 'pybullet'),
                 'rev_msgs_py': ('rev_ros', 'sim_bridge', 'rev_core', 'rev_runtime'),
                 'rev_runtime': ('rev_ros', 'sim_bridge', 'rev_core', 'pybullet', 'torch'),
                 'sim_bridge': ('rev_ros',)}
    offenders = []
    for package, banned in forbidden.items():
        for path in (ROOT / package).rglob('*.py'):
            for name in imported_modules(path):
                if name.split('.')[0] in banned:
                    offenders.append(f'{path.relative_to(ROOT)} imports {name}')
    assert offenders == []


def test_the_checker_sees_a_cli_import(tmp_path, monkeypatch):
    """The import walker is not blind: a planted `from rev_ros.cli.demo import x` is found."""
    planted = ROOT / 'rev_ros' / 'arm' / '_planted_for_test.py'
    planted.write_text('from rev_ros.cli.demo import run\nfrom ..cli import main\n')
    try:
        names = list(imported_modules(planted))
    finally:
        planted.unlink()
    assert 'rev_ros.cli.demo' in names and 'rev_ros.cli' in names
