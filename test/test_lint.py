"""Static checks: pyflakes finds no unused imports, undefined names or similar slips."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ['rev_core', 'rev_msgs_py', 'rev_runtime', 'rev_ros', 'sim_bridge', 'test', 'benchmarks', 'launch',
            'setup.py']


@pytest.mark.linter
def test_pyflakes_is_clean():
    targets = [str(ROOT / p) for p in PACKAGES if (ROOT / p).exists()]
    run = subprocess.run([sys.executable, '-m', 'pyflakes', *targets], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
