"""Checkpoints: round trip, clear errors, resume."""
import json

import numpy as np
import pytest
import torch

from rev_core import checkpoint as ck
from rev_core.model import RevModel
from rev_core.normalizer import Normalizer
from rev_core.synthetic import make_demos, tiny_config
from rev_core.train import LOG_FILE, train


def _save(tmp_path, cfg):
    torch.manual_seed(0)
    model = RevModel(cfg)
    norm = Normalizer.fit(np.random.default_rng(0).normal(size=(50, 8)))
    ck.save_checkpoint(tmp_path, cfg, norm, model, model)
    return model, norm


def test_round_trip(tmp_path):
    cfg = tiny_config()
    model, norm = _save(tmp_path, cfg)
    loaded, cfg2, norm2 = ck.load_model(tmp_path)
    assert cfg2 == cfg
    np.testing.assert_array_equal(norm2.scale, norm.scale)
    for (k, a), (_, b) in zip(model.state_dict().items(), loaded.state_dict().items()):
        assert torch.equal(a, b), k
    assert not list(tmp_path.glob('*.pkl')) and not list(tmp_path.glob('*.pt'))


def test_missing_corrupt_and_mismatched_files_name_the_file(tmp_path):
    cfg = tiny_config()
    _save(tmp_path, cfg)
    (tmp_path / ck.EMA_FILE).write_bytes(b'not a safetensors file')
    with pytest.raises(ck.CheckpointError, match=ck.EMA_FILE):
        ck.load_model(tmp_path)
    (tmp_path / ck.EMA_FILE).unlink()
    with pytest.raises(ck.CheckpointError, match='missing.*' + ck.EMA_FILE):
        ck.load_model(tmp_path)
    bigger = tiny_config()
    bigger.global_head.width = 128
    _save(tmp_path, cfg)
    (tmp_path / ck.CONFIG_FILE).write_text(json.dumps(bigger.to_dict()))
    with pytest.raises(ck.CheckpointError, match='does not match'):
        ck.load_model(tmp_path)
    (tmp_path / ck.NORMALIZER_FILE).write_text('{"offset": [1, 2]}')
    with pytest.raises(ck.CheckpointError, match=ck.NORMALIZER_FILE):
        ck.load_normalizer(tmp_path)
    with pytest.raises(ck.CheckpointError, match=ck.CONFIG_FILE):
        ck.load_config(tmp_path / 'nowhere')


def test_resume_continues_from_saved_step(tmp_path):
    demos = make_demos(2, image_size=32, steps=40)
    cfg = tiny_config(steps=4)
    cfg.train.batch_size, cfg.train.log_every = 8, 1
    train(demos, cfg, tmp_path, progress=False)
    assert json.loads((tmp_path / ck.TRAIN_STATE_FILE).read_text())['step'] == 4
    cfg.train.steps = 7
    summary = train(demos, cfg, tmp_path, resume=True, progress=False)
    assert summary['trained_steps'] == 3
    steps = [json.loads(line)['step'] for line in (tmp_path / LOG_FILE).read_text().splitlines()]
    assert steps == [0, 1, 2, 3, 4, 5, 6]
    assert json.loads((tmp_path / ck.TRAIN_STATE_FILE).read_text())['step'] == 7
    assert (tmp_path / ck.OPTIMIZER_FILE).is_file()


def test_config_without_new_fields_loads_with_legacy_behaviour(tmp_path):
    cfg = tiny_config()
    cfg.local_head.residual_scale = 0.0
    _save(tmp_path, cfg)
    data = json.loads((tmp_path / ck.CONFIG_FILE).read_text())
    del data['local_head']['residual_scale']
    (tmp_path / ck.CONFIG_FILE).write_text(json.dumps(data))
    _, loaded, _ = ck.load_model(tmp_path)
    assert loaded.local_head.residual_scale == 0.0 and loaded == cfg
