"""End to end on synthetic arcs: training lowers the losses, the policy reproduces the arc,
and with a referring point the commanded trajectory passes through it."""
import json

import numpy as np
import pytest
import torch

from rev_core.policy import Observation, RevPolicy
from rev_core.synthetic import make_demos, tiny_config
from rev_core.train import LOG_FILE, train
from rev_core.trajectory import join_segments, resample

# Goals vary by +-1 cm: the test checks that the arc is learnt; inferring a goal from the
# image needs longer training than a unit test affords.
JITTER_M = 0.01


def _rollout(pol, demo, point=None):
    pol.reset(demo.tcp[0], demo.gripper[0])
    pol.set_referring_point(point)
    segs = []
    while not pol.done:
        h = pol.history[-1]
        segs.append(pol.step(Observation(demo.images[0], h[:7], h[7])).poses)
    return join_segments(np.stack(segs))[:, :3]


@pytest.fixture(scope='module')
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp('rev_ckpt')
    cfg = tiny_config(n1=8, n2=5, steps=400)
    demos = make_demos(8, image_size=32, steps=60, goal_jitter_m=JITTER_M)
    summary = train(demos, cfg, out, progress=False)
    return out, cfg, summary


@pytest.mark.slow
def test_losses_go_down(trained):
    out, _, summary = trained
    log = [json.loads(line) for line in (out / LOG_FILE).read_text().splitlines()]
    first, last = log[0], log[-1]
    assert last['mse_gdh'] < 0.2 * first['mse_gdh']
    assert last['mse_ldh'] < 0.2 * first['mse_ldh']
    assert last['cce'] < first['cce']
    assert summary['samples_per_s'] > 0


@pytest.mark.slow
def test_policy_reproduces_arc_and_passes_through_point(trained):
    out, cfg, _ = trained
    pol = RevPolicy.from_checkpoint(out)
    demo = make_demos(1, seed=123, image_size=32, steps=60, goal_jitter_m=JITTER_M)[0]
    traj = _rollout(pol, demo)
    ref = resample(demo.times, demo.tcp, demo.gripper, cfg.trajectory.n)[:, :3]
    assert traj.shape == ref.shape
    assert np.linalg.norm(traj[-1] - ref[-1]) < 0.025  # reaches the goal
    # follows the arc (a straight chord would be 0.12 m off mid-way)
    assert np.max(np.linalg.norm(traj - ref, axis=1)) < 0.05
    mid = len(traj) // 2
    chord = (traj[0] + traj[-1]) / 2
    assert traj[mid, 2] - chord[2] > 0.06  # the arc's lift (0.12 m) is reproduced
    point = np.array([0.30, 0.05, 0.30])
    traj = _rollout(pol, demo, point)
    assert np.min(np.linalg.norm(traj - point, axis=1)) < 0.005
    assert pol.tpp_calls == 1 and pol.k is not None


def test_stop_after_then_resume_is_reproducible(tmp_path):
    """`stop_after` ends a run at a saved step; resuming it gives the same weights every time
    (the recipe a stopped bundled checkpoint is reproduced with)."""
    from safetensors.torch import load_file
    demos = make_demos(3, seed=0)
    weights = []
    for run in ('a', 'b'):
        cfg = tiny_config(n1=4, n2=3, steps=6)
        first = train(demos, cfg, tmp_path / run, progress=False, stop_after=3)
        assert first['stopped_at'] == 3 and first['trained_steps'] == 3
        assert json.loads((tmp_path / run / 'train_state.json').read_text())['step'] == 3
        second = train(demos, tiny_config(n1=4, n2=3, steps=6), tmp_path / run, resume=True, progress=False)
        assert second['stopped_at'] is None and second['trained_steps'] == 3
        weights.append(load_file(str(tmp_path / run / 'ema.safetensors')))
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    one_go = tiny_config(n1=4, n2=3, steps=6)
    train(demos, one_go, tmp_path / 'c', progress=False)
    uninterrupted = load_file(str(tmp_path / 'c' / 'ema.safetensors'))
    assert not all(torch.equal(weights[0][k], v) for k, v in uninterrupted.items()), \
        'a resumed run reseeds its batches (seed + step): it is not the uninterrupted run'
