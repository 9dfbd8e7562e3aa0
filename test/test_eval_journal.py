"""A long `rev eval` loses nothing: finished episodes are journalled as they finish, an
interrupted run resumes with only the missing episodes (and the same outcomes), and an episode
that raises is scored as an 'error' failure instead of ending the run."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from rev_core.summary import summarise
from rev_ros.evaluation import episodes
from rev_ros.evaluation.episodes import run_in_process
from rev_ros.evaluation.journal import JOURNAL_FILE, Journal, JournalMismatch

SEEDS = [10000, 10001]
GRID = [('rev', 'via'), ('none', 'via'), ('none', 'detour'), ('rev', 'plain')]


def _header(rev, dp):
    return {'task': 'pick_place', 'checkpoint': str(rev), 'dp_checkpoint': str(dp), 'guidance_scale': 0.5,
            'ddim_steps': None}


def _same(a, b):
    assert (a.method, a.setting, a.seed, a.task_success, a.failure) == (b.method, b.setting, b.seed,
                                                                         b.task_success, b.failure)
    if a.min_distance_m is not None:
        assert a.min_distance_m == pytest.approx(b.min_distance_m)
    else:
        assert b.min_distance_m is None
    np.testing.assert_allclose(a.tcp_path, b.tcp_path, atol=1e-5)


def test_resumed_run_runs_only_the_missing_episodes_and_equals_an_uninterrupted_one(tiny_checkpoints, tmp_path):
    rev, dp = tiny_checkpoints
    kw = dict(dp_checkpoint=dp, cache_dir=tmp_path / 'cache', progress=False)
    whole = run_in_process('pick_place', rev, SEEDS, GRID, **kw)

    journal = Journal(tmp_path / 'out', _header(rev, dp))
    run_in_process('pick_place', rev, SEEDS, GRID[:2], journal=journal, **kw)  # "interrupted" after two rows
    journal.close()
    with open(tmp_path / 'out' / JOURNAL_FILE, 'a') as f:
        f.write('{"task": "pick_pla')  # a torn line, as kill -9 mid-write leaves it
    resumed = Journal(tmp_path / 'out', _header(rev, dp), resume=True)
    assert len(resumed.done) == 4
    ran = []
    real = episodes.EpisodeRunner.run_group
    episodes.EpisodeRunner.run_group = lambda self, job: ran.append(job) or real(self, job)
    try:
        again = run_in_process('pick_place', rev, SEEDS, GRID, journal=resumed, **kw)
    finally:
        episodes.EpisodeRunner.run_group = real
    assert sorted((m, s, seed) for m, ss, seed, _ in ran for s in ss) == sorted(
        (m, s, seed) for m, s in GRID[2:] for seed in SEEDS)
    for a, b in zip(whole, again):
        _same(a, b)
    resumed.close(remove=True)
    assert not (tmp_path / 'out' / JOURNAL_FILE).exists()


def test_a_journal_of_another_evaluation_is_refused_and_an_unfinished_one_set_aside(tiny_checkpoints, tmp_path):
    rev, dp = tiny_checkpoints
    Journal(tmp_path, _header(rev, dp)).close()
    with pytest.raises(JournalMismatch, match='another evaluation'):
        Journal(tmp_path, dict(_header(rev, dp), guidance_scale=0.9), resume=True)
    fresh = Journal(tmp_path, _header(rev, dp))  # no --resume: the old one is kept aside
    assert fresh.set_aside is not None and fresh.set_aside.exists() and not fresh.done
    fresh.close()


def test_an_episode_that_raises_is_scored_as_an_error_and_the_run_goes_on(tiny_checkpoints, tmp_path, monkeypatch):
    rev, dp = tiny_checkpoints
    real = episodes.EpisodeRunner._run_one

    def flaky(self, method, setting, seed, rep):
        if seed == 10001:
            raise RuntimeError('a numerical edge case')
        return real(self, method, setting, seed, rep)
    monkeypatch.setattr(episodes.EpisodeRunner, '_run_one', flaky)
    out = run_in_process('pick_place', rev, SEEDS, [('rev', 'via')], dp_checkpoint=dp,
                         cache_dir=tmp_path / 'cache', progress=False)
    ok, bad = out
    assert ok.failure != 'error' and len(ok.tcp_path) > 0
    assert bad.failure == 'error' and not bad.task_success and 'numerical edge case' in bad.error
    assert bad.points.shape == (1, 3)  # the setting's point is still known
    row, = summarise(out, 0.01)
    assert row['failures'].get('error') == 1 and row['episodes'] == 2
    assert row['RePR'] <= 0.5 and row['SuR'] == 0.0


@pytest.mark.slow
def test_rev_eval_killed_mid_run_resumes_from_its_journal(tiny_checkpoints, tmp_path):
    rev, dp = tiny_checkpoints
    out = tmp_path / 'eval'
    cmd = [sys.executable, '-m', 'rev_ros.cli.main', 'eval', '--checkpoint', str(rev), '--dp-checkpoint', str(dp),
           '--episodes', '12', '--workers', '1', '--settings', 'via', 'plain', '--methods', 'rev', '--out', str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    journal = out / JOURNAL_FILE
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and (not journal.exists() or len(journal.read_text().splitlines()) < 4):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    kept = len(journal.read_text().splitlines()) - 1
    assert 3 <= kept < 24 and not (out / 'results.json').exists()
    run = subprocess.run(cmd + ['--resume'], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert 'resuming' in run.stdout
    results = json.loads((out / 'results.json').read_text())
    assert sorted(r['episodes'] for r in results['rows']) == [12, 12]
    assert len(results['episodes']) == 24 and not journal.exists()
