"""End to end over real DDS: `rev demo` runs sim_bridge_node, ik_node and policy_node as
separate processes on the bundled checkpoint, through one pick_place-via episode."""
import json
import subprocess
import sys

import pytest

from rev_ros.paths import checkpoint_path

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_demo_episode_passes_through_the_referring_point(tmp_path):
    assert (checkpoint_path('pick_place') / 'config.json').is_file(), 'bundled checkpoint missing'
    out = tmp_path / 'demo'
    run = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', 'demo', '--out', str(out), '--seed', '1000'],
                         capture_output=True, text=True, timeout=400)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    result = json.loads((out / 'result.json').read_text())
    assert result['referring_point'] is not None
    assert result['min_distance_m'] <= 0.05, result
    assert result['passed_point'] is True
    assert all(code == 0 for code in result['exit_codes'].values()), result['exit_codes']
    assert (out / 'demo.mp4').stat().st_size > 10_000
    assert (out / 'tcp_path.png').stat().st_size > 10_000
    assert result['frames'] > 60
    for log in (out / 'logs').glob('*.log'):
        assert 'Traceback' not in log.read_text(), f'{log.name} has a traceback'
