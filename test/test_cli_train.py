"""`rev record-demos` then `rev train` end to end (real sim, real bags, real rev_core training)."""
import json
import subprocess
import sys

import numpy as np
import pytest
from helpers.tiny_policy import TINY_TRAIN_YAML as TINY

from rev_ros.bags import load_episodes
from rev_ros.cli.main import main


def rev(*args, timeout=400):  # a guard against hangs on a loaded machine, not a speed check
    proc = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', *args], capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout + proc.stderr


@pytest.mark.slow
def test_record_then_train_then_resume(tmp_path):
    from rev_core import checkpoint as ck
    bags, ckpt = tmp_path / 'bags', tmp_path / 'ckpt'
    out = rev('record-demos', '--task', 'lift', '--episodes', '2', '--out', str(bags), '--storage', 'sqlite3',
              '--no-depth')
    assert 'expert success rate on lift' in out
    summary = json.loads((bags / 'summary.json').read_text())
    assert summary['seeds'] == [0, 1] and set(summary['success']) == {'0', '1'}
    episodes, errors = load_episodes(bags)
    assert len(episodes) == len(summary['kept_bags']) >= 1 and not errors
    assert episodes[0].depth is None and episodes[0].metadata['task'] == 'lift'
    (bags / 'zz_broken').mkdir()
    (bags / 'zz_broken' / 'metadata.yaml').write_text('not: [a bag')
    (tmp_path / 'tiny.yaml').write_text(TINY)
    out = rev('train', '--task', 'lift', '--bags', str(bags), '--out', str(ckpt), '--config',
              str(tmp_path / 'tiny.yaml'), '--steps', '3', '--seed', '5', '--threads', '2')
    assert 'skipping bag' in out and 'zz_broken' in out
    model, cfg, normalizer = ck.load_model(ckpt)
    assert (cfg.trajectory.n1, cfg.trajectory.n2, cfg.train.seed, cfg.train.num_threads) == (16, 9, 5, 2)
    info = json.loads((ckpt / 'train_info.json').read_text())['runs'][0]
    assert info['num_demos'] == len(episodes) and info['summary']['steps'] == 3
    assert any('zz_broken' in bag for bag in info['skipped'])
    assert (ckpt / 'TRAINING.md').read_text().count('## Run') == 1
    rev('train', '--task', 'lift', '--bags', str(bags), '--out', str(ckpt), '--steps', '5', '--resume')
    assert json.loads((ckpt / 'train_state.json').read_text())['step'] == 5
    runs = json.loads((ckpt / 'train_info.json').read_text())['runs']
    assert [r['summary']['trained_steps'] for r in runs] == [3, 2] and runs[1]['resume']
    assert all(np.isfinite(r['summary']['last']['loss']) for r in runs)


def test_train_refuses_unusable_input(tmp_path, capsys):
    (tmp_path / 'bags').mkdir()
    assert main(['train', '--task', 'lift', '--bags', str(tmp_path / 'bags'), '--out', str(tmp_path / 'c')]) == 2
    assert 'no usable demonstrations' in capsys.readouterr().out
    assert main(['train', '--task', 'lift', '--bags', str(tmp_path / 'nope'), '--out', str(tmp_path / 'c')]) == 2
    assert 'no such directory' in capsys.readouterr().out
    (tmp_path / 'c').mkdir()
    (tmp_path / 'c' / 'train_state.json').write_text('{}')
    assert main(['train', '--task', 'lift', '--bags', str(tmp_path / 'bags'), '--out', str(tmp_path / 'c')]) == 2
    assert 'already holds a checkpoint' in capsys.readouterr().out
