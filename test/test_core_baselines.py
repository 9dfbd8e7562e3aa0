"""Baselines of rev_core (dp_concat, guided, none) through `load_method`, on tiny models."""
import numpy as np
import pytest
import torch

from rev_core import checkpoint as ck
from rev_core.dp_model import CHUNK, METHOD_FILE, DpModel, DpTrainingSet, chunk_at
from rev_core.guidance import guidance_step
from rev_core.methods import METHOD_NAMES, checkpoint_method, load_method
from rev_core.policy import Observation
from rev_core.synthetic import make_demos, tiny_config
from rev_core.train import train

N1, N2 = 6, 5


@pytest.fixture(scope='module')
def checkpoints(tmp_path_factory):
    root = tmp_path_factory.mktemp('ckpt')
    demos = make_demos(6, seed=1)
    out = {}
    for method in ('rev', 'dp_concat'):
        cfg = tiny_config(n1=N1, n2=N2, steps=6)
        summary = train(demos, cfg, root / method, progress=False, method=method)
        assert np.isfinite(summary['last']['loss'])
        out[method] = root / method
    return out


def _observation(pose):
    return Observation(np.full((32, 32, 3), 40, np.uint8), np.asarray(pose, float), 0.0)


def _episode(policy, point):
    start = np.array([0.25, -0.1, 0.2, 1.0, 0.0, 0.0, 0.0])
    policy.set_referring_point(point)
    policy.reset(start, 0.0)
    pose, segments = start, []
    while not policy.done:
        seg = policy.step(_observation(pose))
        assert seg.poses.shape == (N2, 7) and seg.gripper.shape == (N2,)
        assert np.all(seg.poses[:, 6] >= 0) and np.allclose(np.linalg.norm(seg.poses[:, 3:], axis=1), 1)
        segments.append(seg)
        pose = seg.poses[-1]
    return segments


def test_dp_training_set_chunks_start_at_the_current_pose():
    cfg = tiny_config(n1=N1, n2=N2)
    data = DpTrainingSet(make_demos(3, seed=0), cfg)
    batch = data.sample_batch(np.random.default_rng(0), 16)
    h = 2 * (N2 - 1) + 1
    assert batch[CHUNK].shape == (16, h, 8)
    assert torch.allclose(batch['obs_proprio'], batch[CHUNK][:, 0])
    fine = np.arange(10)[:, None] * np.ones((1, 8))
    assert np.array_equal(chunk_at(fine, 7, 5)[:, 0], [7, 8, 9, 9, 9])
    loss = DpModel(cfg).compute_loss(batch)
    assert loss['loss'].requires_grad and torch.isfinite(loss['loss'])
    residual = DpModel(cfg, chunk='residual')
    delta = residual.to_delta(batch[CHUNK])
    assert torch.all(delta[:, 0, :7] == 0)
    assert torch.allclose(residual.from_delta(delta, batch[CHUNK][:, 0]), batch[CHUNK], atol=1e-6)
    assert DpModel(cfg).to_delta(batch[CHUNK]) is batch[CHUNK]  # absolute chunks (the default)


def test_guidance_step_pulls_the_nearest_entry_onto_the_point():
    pos = torch.tensor([[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.5, 0.0, 0.0]]])
    point = torch.tensor([0.12, 0.0, 0.0])
    moved = guidance_step(pos, point, 1.0)
    assert torch.allclose(moved[0, 1], point, atol=1e-3)  # nearest entry, softmax weight ~ 1
    assert torch.allclose(moved[0, 2], pos[0, 2], atol=1e-6)  # far entries untouched
    assert torch.equal(guidance_step(pos, point, 0.0), pos)


def test_every_method_loads_and_runs_an_episode(checkpoints):
    assert checkpoint_method(checkpoints['rev']) == 'rev'
    assert checkpoint_method(checkpoints['dp_concat']) == 'dp_concat'
    assert (checkpoints['dp_concat'] / METHOD_FILE).is_file()
    point = np.array([0.3, 0.0, 0.25])
    for method in METHOD_NAMES:
        ckpt = checkpoints['dp_concat' if method == 'dp_concat' else 'rev']
        segments = _episode(load_method(ckpt, method), point)
        assert len(segments) == N1 - 1, method
    guided_dp = load_method(checkpoints['dp_concat'], 'guided', guidance_scale=0.5)
    assert guided_dp.condition_on_point is False and guided_dp.guidance_scale == 0.5
    with pytest.raises(ValueError, match='ReV checkpoint'):
        load_method(checkpoints['rev'], 'dp_concat')
    with pytest.raises(ValueError, match='unknown method'):
        load_method(checkpoints['rev'], 'nope')
    with pytest.raises(ck.CheckpointError):
        load_method(checkpoints['rev'] / 'missing', 'rev')


def test_none_never_sees_the_point_and_guidance_moves_the_plan(checkpoints):
    point = np.array([0.45, 0.2, 0.35])
    none = load_method(checkpoints['rev'], 'none', seed=3)
    plain = load_method(checkpoints['rev'], 'rev', seed=3)
    a = _episode(none, point)
    b = _episode(plain, None)
    assert none.point is None and all(s.k is None for s in a)
    assert all(np.array_equal(x.poses, y.poses) for x, y in zip(a, b))

    def closest(segments):
        path = np.concatenate([s.poses[:, :3] for s in segments])
        return np.min(np.linalg.norm(path - point, axis=1))
    for ckpt in (checkpoints['rev'], checkpoints['dp_concat']):
        free = closest(_episode(load_method(ckpt, 'guided', guidance_scale=0.0, seed=2), point))
        pulled = closest(_episode(load_method(ckpt, 'guided', guidance_scale=1.0, seed=2), point))
        assert pulled < free, (ckpt, pulled, free)


def test_dp_concat_eval_candidates_load_as_dp_concat(tmp_path):
    """--eval-every on a dp_concat run: each candidate carries method.json, so it is evaluated
    (and kept in best/) as dp_concat, not rejected as a ReV checkpoint."""
    loaded = []

    def evaluate(candidate):
        loaded.append(type(load_method(candidate, 'dp_concat')).__name__)
        return 0.5

    summary = train(make_demos(4, seed=2), tiny_config(n1=N1, n2=N2, steps=4), tmp_path, progress=False,
                    method='dp_concat', evaluate=evaluate, eval_every=2)
    assert loaded == ['DpPolicy', 'DpPolicy'], loaded
    assert [e['success_rate'] for e in summary['evaluations']] == [0.5, 0.5]
    assert checkpoint_method(tmp_path / 'best') == 'dp_concat'
