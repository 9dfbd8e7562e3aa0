"""`rev eval` episodes in worker processes give the same outcomes as in one process, and the
table carries Wilson intervals and failure counts."""
import json
import subprocess
import sys

import numpy as np
import pytest

from rev_core.summary import wilson_interval
from rev_ros.evaluation.episodes import run_in_process

GRID = [('rev', 'via'), ('rev', 'plain'), ('none', 'detour'), ('dp_concat', 'ood_0.2'), ('guided', 'via'),
        ('rev', 'moving')]


@pytest.mark.slow
def test_outcomes_do_not_depend_on_the_number_of_workers(tiny_checkpoints, tmp_path):
    rev, dp = tiny_checkpoints
    kw = dict(dp_checkpoint=dp, cache_dir=tmp_path / 'cache', progress=False)
    one = run_in_process('pick_place', rev, [10000, 10001], GRID, workers=1, **kw)
    two = run_in_process('pick_place', rev, [10000, 10001], GRID, workers=2, **kw)
    assert [(o.method, o.setting, o.seed) for o in one] == [(m, s, x) for m, s in GRID for x in (10000, 10001)]
    for a, b in zip(one, two):
        assert (a.method, a.setting, a.seed, a.task_success, a.failure) == (b.method, b.setting, b.seed,
                                                                             b.task_success, b.failure)
        assert a.min_distance_m == b.min_distance_m
        assert np.array_equal(a.tcp_path, b.tcp_path) and np.array_equal(a.points, b.points)
    assert all(o.failure is not None for o in one)  # a 6-step episode never finishes a task
    assert len(list((tmp_path / 'cache').rglob('*.npy'))) == 2  # the expert ran once per detour seed


def test_wilson_interval():
    lo, hi = wilson_interval(62, 100)
    assert lo == pytest.approx(0.5220, abs=1e-3) and hi == pytest.approx(0.7093, abs=1e-3)
    assert wilson_interval(0, 100)[0] == 0.0 and wilson_interval(0, 100)[1] == pytest.approx(0.0370, abs=1e-3)
    assert wilson_interval(100, 100) == (pytest.approx(0.9630, abs=1e-3), 1.0)
    assert wilson_interval(0, 0) == (0.0, 1.0)


@pytest.mark.slow
def test_rev_eval_cli_writes_intervals_failures_and_paths(tiny_checkpoints, tmp_path):
    rev, dp = tiny_checkpoints
    out = tmp_path / 'eval'
    run = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', 'eval', '--checkpoint', str(rev),
                          '--dp-checkpoint', str(dp), '--episodes', '2', '--workers', '2', '--settings', 'via',
                          '--methods', 'rev', 'dp_concat', '--out', str(out)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert 'episodes/s' in run.stdout + run.stderr
    results = json.loads((out / 'results.json').read_text())
    assert results['meta']['workers'] == 2 and results['meta']['dp_checkpoint'] == str(dp)
    for row in results['rows']:
        assert 0 <= row['SuR_ci'][0] <= row['SuR'] <= row['SuR_ci'][1] <= 1
        assert sum(row['failures'].values()) == row['episodes'] - round(row['SuR'] * row['episodes'])
    paths = np.load(out / 'results_paths.npz')
    assert paths['tcp:rev|via|10000'].shape[1] == 3 and paths['points:dp_concat|via|10001'].shape == (1, 3)
    assert '% (' in (out / 'results.md').read_text()
    report = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', 'report', '--results', str(out),
                             '--out', str(tmp_path / 'report'), '--settings', 'via'],
                            capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stdout[-2000:] + report.stderr[-2000:]
    md = (tmp_path / 'report' / 'report.md').read_text()
    assert '| pick_place | via | dp_concat | 2 |' in md and 'Reproduce: `rev eval' in md
    for name in ('sur_repr.png', 'trajectories_pick_place_via.png'):
        assert (tmp_path / 'report' / name).stat().st_size > 10_000


def test_path_keys_tell_repeats_apart():
    from rev_ros.evaluation.outcomes import path_key
    assert path_key('rev', 'via', 3) == 'rev|via|3' and path_key('rev', 'via', 3, 2) == 'rev|via|3|2'
