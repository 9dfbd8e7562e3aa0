"""`colcon build` of the repository, then every executable resolved and run as `ros2 run` would.

The build goes to a temporary directory (build, install and log bases), so the source tree stays
clean. Executables come from setup.py's console_scripts (the NODES dict plus `rev`).
"""
import ast
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
PACKAGE = 'rev_ros'
BUILD_TIMEOUT_S = 300
HELP_TIMEOUT_S = 120
BUILD_LEFTOVERS = ('build', 'install', 'log')


def console_scripts():
    """Executable names declared in setup.py: the keys of its NODES dict, then 'rev'."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', None) == 'NODES' for t in node.targets):
            return list(ast.literal_eval(node.value)) + ['rev']
    raise AssertionError('setup.py has no NODES dict')


def source_leftovers():
    """Build outputs that a build could leave in the source tree."""
    found = {name for name in BUILD_LEFTOVERS if (REPO / name).exists()}
    return found | {str(p.relative_to(REPO)) for p in REPO.glob('*.egg-info')}


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    """Install prefix of a fresh merged colcon build of the repository."""
    colcon = Path(sys.executable).parent / 'colcon'  # the venv's colcon, beside this interpreter
    if not colcon.is_file():
        colcon = shutil.which('colcon')
    if not colcon:
        pytest.skip('colcon is not installed (pip install colcon-common-extensions)')
    root = tmp_path_factory.mktemp('colcon')
    before = source_leftovers()
    cmd = [str(colcon), '--log-base', str(root / 'log'), 'build', '--base-paths', str(REPO),
           '--build-base', str(root / 'build'), '--install-base', str(root / 'install'),
           '--merge-install', '--event-handlers', 'console_direct-']
    result = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)
    assert result.returncode == 0, f'colcon build failed:\n{result.stdout}\n{result.stderr}'
    assert source_leftovers() == before, 'colcon build left files in the source tree'
    return root / 'install'


def run_env(prefix: Path) -> dict:
    """Environment of a shell that sourced the install: ament index and site-packages first."""
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(filter(None, [str(prefix), env.get('AMENT_PREFIX_PATH')]))
    site = prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' / 'site-packages'
    assert site.is_dir(), f'no site-packages in the install: {site}'
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(site), env.get('PYTHONPATH')]))
    return env


def resolve_executable(env: dict, name: str) -> Path:
    """`ros2 run rev_ros <name>` resolution: <package prefix>/lib/rev_ros/<name>."""
    code = (f'from ament_index_python.packages import get_package_prefix; '
            f'print(get_package_prefix({PACKAGE!r}))')
    result = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                            timeout=60, cwd=env['AMENT_PREFIX_PATH'].split(os.pathsep)[0])
    assert result.returncode == 0, result.stderr
    return Path(result.stdout.strip()) / 'lib' / PACKAGE / name


def test_package_is_indexed_and_shares_config(install):
    share = install / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (share / PACKAGE / 'package.xml').is_file()
    assert (share / PACKAGE / 'config' / 'robots' / 'piper.urdf').is_file()
    assert (share / PACKAGE / 'config' / 'piper.yaml').is_file()


def test_installed_python_packages_are_used(install):
    env = run_env(install)
    code = 'import rev_ros, rev_msgs_py, rev_runtime, rev_core, sim_bridge; print(rev_msgs_py.__file__)'
    result = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                            timeout=60, cwd=install)  # not the checkout, which `python -c` would import
    assert result.returncode == 0, result.stderr
    assert Path(result.stdout.strip()).is_relative_to(install), result.stdout


@pytest.mark.parametrize('name', console_scripts())
def test_executable_runs_help(install, name):
    env = run_env(install)
    exe = resolve_executable(env, name)
    assert exe.is_relative_to(install)
    assert exe.is_file(), f'{exe} missing'
    assert exe.stat().st_mode & stat.S_IXUSR, f'{exe} is not executable'
    result = subprocess.run([str(exe), '--help'], env=env, capture_output=True, text=True,
                            timeout=HELP_TIMEOUT_S, stdin=subprocess.DEVNULL, cwd=install)
    assert result.returncode == 0, f'{name} --help exited {result.returncode}:\n{result.stdout}\n{result.stderr}'
    assert 'usage' in result.stdout.lower(), result.stdout
