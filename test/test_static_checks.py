"""Static checks with the pinned tools: ruff finds no lint (pyproject.toml [tool.ruff]: E, F, W,
lines <= 120) and mypy no type error in the packages [tool.mypy] lists."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RUFF_TARGETS = ('rev_core', 'rev_msgs_py', 'rev_runtime', 'rev_ros', 'sim_bridge', 'test', 'launch', 'setup.py')

pytestmark = pytest.mark.linter


def run_tool(*args: str) -> subprocess.CompletedProcess:
    """`python -m <args>` from the repository root (so the tools read its pyproject.toml)."""
    return subprocess.run([sys.executable, '-m', *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_ruff_check_is_clean():
    run = run_tool('ruff', 'check', '--no-fix', *RUFF_TARGETS)
    assert run.returncode == 0, run.stdout + run.stderr


def test_mypy_is_clean():
    run = run_tool('mypy')  # files and options from [tool.mypy]
    assert run.returncode == 0, run.stdout + run.stderr
