"""`rev eval` and `rev bench policy` end with one clear line for an unusable checkpoint (issue 11, item 8)."""
import shutil

import numpy as np
import pytest

from rev_ros.cli.main import main
from rev_ros.paths import checkpoint_path


@pytest.fixture
def bad_checkpoint(tmp_path):
    """The bundled lift checkpoint with its weights replaced by random bytes."""
    ckpt = tmp_path / 'bad'
    shutil.copytree(checkpoint_path('lift'), ckpt)
    weights = next(ckpt.glob('*.safetensors'))
    weights.write_bytes(np.random.default_rng(0).integers(0, 256, 1000, dtype=np.uint8).tobytes())
    return ckpt


@pytest.mark.parametrize('argv', [
    ['eval', '--task', 'lift', '--episodes', '1', '--settings', 'plain', '--methods', 'rev'],
    ['bench', 'policy', '--steps', '2', '--train-steps', '0'],
])
def test_bad_checkpoint_gives_one_line(bad_checkpoint, tmp_path, capsys, argv):
    argv = argv + ['--checkpoint', str(bad_checkpoint), '--out', str(tmp_path / 'out')]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'unusable checkpoint' in err[0] and str(bad_checkpoint) in err[0], err
    assert 'Traceback' not in err[0]
