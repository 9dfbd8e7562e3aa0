"""`rev bench ik` figures (no ROS part): they exist, are sane and are written as JSON."""
import json
from types import SimpleNamespace

from rev_ros.bench import ik


def test_bench_ik_writes_figures(tmp_path):
    out = tmp_path / 'ik.json'
    args = SimpleNamespace(targets=200, cycles=300, ros=False, ros_seconds=0.0, rate_hz=200.0,
                           seed=1, out=str(out))
    assert ik.run(args) == 0
    figures = json.loads(out.read_text())
    assert figures['ik_new_target']['converged_fraction'] == 1.0
    assert figures['ik_new_target']['iterations_p99'] <= 3
    for key in ('ik_new_target', 'ruckig_update', 'servo_cycle_incl_ik'):
        f = figures[key]
        assert 0.0 < f['median_ms'] <= f['p99_ms'] <= f['max_ms']
    # no speed threshold here: the benchmark reports the figures, the README states them
