"""`rev bench executor` runs both executor kinds and a polled subscription over real DDS and writes its figures."""
import json
import subprocess
import sys

import pytest


@pytest.mark.slow
def test_bench_executor_writes_every_kind(tmp_path):
    out = tmp_path / 'executor.json'
    proc = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', 'bench', 'executor', '--seconds', '1.5',
                           '--rate', '100', '--out', str(out)], capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = {r['kind']: r for r in json.loads(out.read_text())['rows']}
    assert set(rows) == {'events', 'single', 'polled'}
    for row in rows.values():  # figures, not a speed target: delivered messages and a CPU time per message
        assert row['messages'] > 50, row
        assert row['cpu_us_per_message'] > 0 and row['cpu_percent'] > 0
    assert 'us per message' in proc.stdout
