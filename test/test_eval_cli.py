"""`rev eval` on a couple of episodes writes a well-formed results table, and the
summary (rev_core.summary) matches the paper's metric definitions on hand-made outcomes."""
import json
import subprocess
import sys

import numpy as np
import pytest

from rev_core.summary import summarise
from rev_ros.evaluation.outcomes import EpisodeOutcome
from rev_ros.evaluation.report import markdown_table
from rev_ros.paths import checkpoint_path


def _outcome(setting, success, dist, speed):
    t = np.arange(31)[:, None]
    path = np.hstack([speed * t, 0 * t, 0 * t]).astype(float)
    return EpisodeOutcome('pick_place', setting, 'rev', 0, success, dist, path, 1 / 30)


def test_summary_follows_the_paper_definitions():
    outcomes = [_outcome('via', True, 0.01, 0.002), _outcome('via', False, 0.02, 0.002),
                _outcome('via', True, 0.20, 0.002), _outcome('via', True, 0.04, 0.004)]
    (row,) = summarise(outcomes, sms_lambda=0.01)
    assert row['episodes'] == 4
    assert row['RePR'] == pytest.approx(3 / 4)       # d <= 5 cm in three roll-outs
    assert row['SuR'] == pytest.approx(2 / 4)        # ... and task success in two
    # SmS averages exp(-J / lambda) over the two SuR roll-outs; J = mean step length.
    assert row['SmS'] == pytest.approx(np.mean([np.exp(-0.002 / 0.01), np.exp(-0.004 / 0.01)]))
    assert row['RePR_ci'] == pytest.approx([0.3006, 0.9544], abs=1e-3)  # Wilson 95%, 3 of 4
    assert row['SuR_ci'][0] < 0.5 < row['SuR_ci'][1]
    assert row['failures'] == {}  # hand-made outcomes carry no failure label
    table = markdown_table([row])
    assert '| pick_place | via | rev | 4 | 75% (30-95) | 50% (15-85) |' in table


def test_plain_setting_has_no_repr():
    (row,) = summarise([_outcome('plain', True, None, 0.001), _outcome('plain', False, None, 0.001)], 0.01)
    assert row['RePR'] is None and row['SuR'] == pytest.approx(0.5)


@pytest.mark.slow
def test_rev_eval_cli_writes_table(tmp_path):
    ckpt = checkpoint_path('pick_place')
    out = tmp_path / 'eval'
    run = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', 'eval', '--checkpoint', str(ckpt),
                          '--episodes', '1', '--settings', 'via', 'plain', '--methods', 'rev', 'linear',
                          '--out', str(out)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    results = json.loads((out / 'results.json').read_text())
    assert len(results['episodes']) == 4
    assert {(r['setting'], r['method']) for r in results['rows']} == {
        ('via', 'rev'), ('plain', 'rev'), ('via', 'linear'), ('plain', 'linear')}
    lines = (out / 'results.md').read_text().strip().splitlines()
    table = [line for line in lines if line.startswith('|')]
    assert len(table) == 2 + 4
    assert all(line.count('|') == table[0].count('|') for line in table)
    via_rev = next(r for r in results['rows'] if r['setting'] == 'via' and r['method'] == 'rev')
    assert via_rev['RePR'] == 1.0, 'exact inpainting of anchor k must bring the tcp within 5 cm'


def test_ros_path_resamples_to_the_control_rate():
    from rev_ros.evaluation.through_nodes import resample
    samples = [(10.0 + 0.005 * i, np.array([0.001 * i, 0.0, 0.2])) for i in range(201)]  # 200 Hz, 1 s
    path = resample(samples, 1 / 30)
    assert path.shape == (31, 3)
    assert np.allclose(path[:, 0], 0.2 * np.arange(31) / 30, atol=1e-9)


def test_ddim_steps_override_reaches_every_method():
    from rev_ros.evaluation.episodes import EpisodeRunner, EvalSpec
    runner = EpisodeRunner(EvalSpec('pick_place', str(checkpoint_path('pick_place')), cache_dir=None, ddim_steps=3))
    try:
        assert runner.policy('rev').ddim_steps == 3 and runner.policy('linear').ddim_steps == 3
    finally:
        runner.close()
    default = EpisodeRunner(EvalSpec('pick_place', str(checkpoint_path('pick_place')), cache_dir=None))
    try:
        assert default.policy('rev').ddim_steps == default.policy('rev').cfg.diffusion.ddim_steps
    finally:
        default.close()
