"""End to end over real DDS, checked from outside: `rev demo` rolls the policy out unsteered,
then runs sim_bridge_node, ik_node, policy_node and image_click_to_point as separate processes on
the bundled checkpoint through one pick_place episode steered through the seed's detour point."""
import json
import re
import subprocess
import sys

import pytest

from rev_ros.paths import checkpoint_path

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DISTANCES = re.compile(r'unsteered path misses the point by ([\d.]+) cm; steered path passes within ([\d.]+) cm '
                       r'\(tolerance 5 cm\)')


def test_demo_steers_through_a_point_the_unsteered_path_misses(tmp_path):
    assert (checkpoint_path('pick_place') / 'config.json').is_file(), 'bundled checkpoint missing'
    out = tmp_path / 'demo'
    run = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', 'demo', '--out', str(out), '--seed', '1000'],
                         capture_output=True, text=True, timeout=400)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    found = DISTANCES.search(run.stdout)
    assert found, run.stdout[-3000:]
    unsteered_cm, steered_cm = float(found.group(1)), float(found.group(2))
    assert unsteered_cm >= 8.0, run.stdout[-3000:]
    assert steered_cm <= 5.0, run.stdout[-3000:]
    assert 'detour point' in run.stdout and 'unsteered (in-process roll-out' in run.stdout
    assert re.search(r'steered \(three nodes over DDS\): task (SUCCESS|FAILED)', run.stdout)
    assert (out / 'demo.mp4').stat().st_size > 10_000
    assert (out / 'tcp_path.png').stat().st_size > 10_000
    result = json.loads((out / 'result.json').read_text())
    assert result['point_kind'] == 'detour' and result['unsteered_miss_m'] >= 0.08, result
    assert set(result['exit_codes']) == {'sim_bridge_node', 'ik_node', 'policy_node', 'image_click_to_point'}
    assert all(code == 0 for code in result['exit_codes'].values()), result['exit_codes']
    assert result['frames'] > 60
    for log in (out / 'logs').glob('*.log'):
        assert 'Traceback' not in log.read_text(), f'{log.name} has a traceback'
