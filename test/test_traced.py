"""The traced networks (rev_core.traced) give the eager numbers bit for bit, on the bundled
checkpoint; a module that cannot be traced, or too many signatures, run eagerly."""
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from rev_core.policy import Observation, RevPolicy
from rev_core.traced import TracedCall

CKPT = Path(__file__).resolve().parents[1] / 'checkpoints' / 'pick_place'
POINTS = [np.array([0.30, 0.05, 0.15]), np.array([0.25, -0.10, 0.20])]


def _episode_steps(pol, steps):
    """`steps` steps of a fresh episode with POINTS (TPP runs in the first)."""
    pose = np.array([0.25, 0.0, 0.25, 0.0, 1.0, 0.0, 0.0])
    pol.reset(pose, 0.0)
    pol.set_referring_points(POINTS)
    image = np.zeros((128, 128, 3), dtype=np.uint8)
    return [pol.step(Observation(image=image, tcp_pose=pose, gripper=0.0)) for _ in range(steps)]


def _episode(trace: bool, steps: int = 8):
    """Segments of one episode with two points, the same images and seed for both runs."""
    pol = RevPolicy.from_checkpoint(CKPT, seed=3, trace=trace)
    pose = np.array([0.25, 0.0, 0.25, 0.0, 1.0, 0.0, 0.0])
    pol.reset(pose, 0.0)
    pol.set_referring_points(POINTS)
    images = np.random.default_rng(1).integers(0, 256, (steps, 128, 128, 3), dtype=np.uint8)
    return [pol.step(Observation(image=img, tcp_pose=pose, gripper=0.0)) for img in images]


def test_a_traced_policy_plans_exactly_what_the_eager_one_does():
    eager, traced = _episode(False), _episode(True)
    assert traced[0].ks == eager[0].ks and all(k is not None for k in eager[0].ks)
    for a, b in zip(eager, traced):
        np.testing.assert_array_equal(a.anchors, b.anchors)
        np.testing.assert_array_equal(a.poses, b.poses)
        np.testing.assert_array_equal(a.gripper, b.gripper)


def test_switching_trace_off_runs_the_modules_themselves():
    pol = RevPolicy.from_checkpoint(CKPT, trace=False)
    _episode_steps(pol, 1)
    assert not pol.trace and pol._net and all(not call.enabled for call in pol._net.values())
    pol.trace = True
    _episode_steps(pol, 1)
    assert all(call.enabled and call._traces for call in pol._net.values())


def test_a_network_replaced_on_the_model_is_the_one_that_runs():
    pol = RevPolicy.from_checkpoint(CKPT)
    _episode_steps(pol, 1)
    calls = []
    original = pol.model.tpp

    class Spy(nn.Module):
        def forward(self, *args):
            calls.append(1)
            return original(*args)
    pol.model.tpp = Spy()
    _episode_steps(pol, 1)
    assert calls


class _DataDependent(nn.Module):
    """A forward with Python control flow on a value: tracing it raises (strict=True default
    for dicts) -> the call must fall back to eager and still be right."""

    def forward(self, x):
        return {'y': x * 2}  # a dict output cannot be traced


def test_an_untraceable_module_runs_eagerly_with_a_warning():
    call = TracedCall(_DataDependent().eval())
    with pytest.warns(UserWarning, match='runs eagerly'):
        out = call(torch.ones(2))
    assert call.failed and torch.equal(out['y'], torch.full((2,), 2.0))
    assert torch.equal(call(torch.ones(3))['y'], torch.full((3,), 2.0))  # eager from then on


def test_new_signatures_beyond_the_limit_run_eagerly():
    lin = nn.Linear(4, 2).eval()
    call = TracedCall(lin, max_traces=2)
    with torch.no_grad():
        for rows in (1, 2, 3):
            x = torch.randn(rows, 4)
            assert torch.equal(call(x), lin(x))
    assert len(call._traces) == 2


def test_a_module_in_training_mode_is_not_traced():
    lin = nn.Linear(4, 2).train()
    call = TracedCall(lin)
    x = torch.randn(1, 4, requires_grad=True)
    call(x).sum().backward()
    assert x.grad is not None and not call._traces


def test_warm_up_traces_everything_and_changes_nothing_the_episode_sees():
    plain = _episode(True, steps=3)
    pol = RevPolicy.from_checkpoint(CKPT, seed=3)
    assert pol.warm_up() > 0.0
    assert all(call._traces for call in pol._net.values())  # encoder, tpp, gdh, ldh
    pose = np.array([0.25, 0.0, 0.25, 0.0, 1.0, 0.0, 0.0])
    pol.reset(pose, 0.0)
    pol.set_referring_points(POINTS)
    images = np.random.default_rng(1).integers(0, 256, (8, 128, 128, 3), dtype=np.uint8)
    for ref, img in zip(plain, images):
        np.testing.assert_array_equal(pol.step(Observation(image=img, tcp_pose=pose, gripper=0.0)).anchors,
                                      ref.anchors)


def test_after_warm_up_no_step_traces_a_network_or_runs_a_trace_for_its_first_or_second_time(monkeypatch):
    """A trace is made on a signature's first call and optimised on its second: both make that
    step slow (the node's first plain step paid for the GDH batch of one, which its warm-up never
    ran). After warm_up, a step through a new point and plain steps use only signatures the
    warm-up ran at least twice."""
    from rev_core import traced
    calls = {}
    real = TracedCall.__call__

    def counted(self, *args):
        key = (type(self.module).__name__, traced.signature(args))
        calls[key] = calls.get(key, 0) + 1
        return real(self, *args)
    monkeypatch.setattr(TracedCall, '__call__', counted)
    pol = RevPolicy.from_checkpoint(CKPT, seed=3)
    pol.warm_up()
    warmed = dict(calls)
    assert {n for n, _ in warmed} >= {type(getattr(pol.model, m)).__name__ for m in ('encoder', 'tpp', 'gdh', 'ldh')}
    assert all(count >= 2 for count in warmed.values()), warmed
    _episode_steps(pol, 4)  # TPP for two points, then plain steps
    assert set(calls) <= set(warmed), set(calls) - set(warmed)
