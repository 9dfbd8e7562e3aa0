"""RevPolicy behaviour on an untrained tiny model (the maths holds without training)."""
import numpy as np
import pytest

from rev_core.policy import RevPolicy
from helpers.tiny_policy import observation, tiny_parts, tiny_policy

N1, N2 = 6, 5


@pytest.fixture(scope='module')
def parts():
    return tiny_parts(N1, N2)


_policy = tiny_policy
_obs = observation


def test_history_grows_by_commanded_anchor_until_done(parts):
    pol, demo = _policy(parts)
    np.testing.assert_allclose(pol.history[0, :3], demo.tcp[0, :3])
    for step in range(N1 - 1):
        before = pol.history[-1].copy()
        seg = pol.step(_obs(pol, demo))
        assert seg.i == step and seg.poses.shape == (N2, 7) and seg.gripper.shape == (N2,)
        assert len(pol.history) == step + 2
        np.testing.assert_array_equal(seg.poses[0, :3], before[:3])  # continues exactly
        np.testing.assert_array_equal(seg.poses[-1, :3], pol.history[-1, :3])
        np.testing.assert_array_equal(seg.anchors[: step + 2, :3], pol.history[:, :3])
        assert np.all(seg.poses[:, 6] >= 0) and set(np.unique(seg.gripper)) <= {0.0, 1.0}
        assert {'encode_ms', 'gdh_ms', 'interp_ms', 'total_ms'} <= set(seg.timings)
    assert pol.done
    hold = pol.step(_obs(pol, demo))
    assert np.all(hold.poses == hold.poses[0]) and len(pol.history) == N1


def test_referring_point_is_on_the_commanded_trajectory(parts):
    pol, demo = _policy(parts)
    point = np.array([0.33, 0.02, 0.31])
    pol.set_referring_point(point)
    poses = []
    while not pol.done:
        seg = pol.step(_obs(pol, demo))
        poses.append(seg.poses[:, :3])
    assert pol.k is not None and 0 < pol.k < N1
    dist = np.min(np.linalg.norm(np.concatenate(poses) - point, axis=1))
    assert dist < 0.005 and dist == 0.0


def test_tpp_once_per_point_and_reset_on_move(parts):
    pol, demo = _policy(parts)
    pol.set_referring_point([0.3, 0.0, 0.3])
    pol.step(_obs(pol, demo))
    pol.step(_obs(pol, demo))
    assert pol.tpp_calls == 1 and len(pol.history) == 3
    pol.set_referring_point([0.305, 0.0, 0.3])  # 5 mm: same point
    pol.step(_obs(pol, demo))
    assert pol.tpp_calls == 1 and len(pol.history) == 4
    current = pol.history[-1].copy()
    pol.set_referring_point([0.3, 0.1, 0.3])  # moved 10 cm: restart from the current pose
    seg = pol.step(_obs(pol, demo))
    assert pol.tpp_calls == 2 and len(pol.history) == 2 and seg.i == 0
    np.testing.assert_allclose(pol.history[0, :3], current[:3])
    pol.set_referring_point(None)
    pol.step(_obs(pol, demo))
    assert pol.k is None and pol.tpp_calls == 2 and len(pol.history) == 3


def test_tpp_every_n_reruns(parts):
    pol, demo = _policy(parts, tpp_every=2)
    pol.set_referring_point([0.3, 0.0, 0.3])
    for _ in range(N1 - 1):
        pol.step(_obs(pol, demo))
    assert pol.tpp_calls == 3  # steps 0, 2, 4


@pytest.mark.parametrize('name', ['linear', 'cubic', 'min_snap'])
def test_baseline_interpolators_hit_anchors(parts, name):
    pol, demo = _policy(parts, interpolator=name)
    seg = pol.step(_obs(pol, demo))
    np.testing.assert_array_equal(seg.poses[-1, :3], pol.history[-1, :3])
    np.testing.assert_array_equal(seg.poses[0, :3], pol.history[0, :3])


def test_bad_arguments(parts):
    model, cfg, norm, _ = parts
    with pytest.raises(ValueError):
        RevPolicy(model, cfg, norm, interpolator='spline9')
    with pytest.raises(ValueError):
        RevPolicy(model, cfg, norm, tpp_every=0)
    for scale in (-0.1, 1.5):
        with pytest.raises(ValueError, match='noise_scale'):
            RevPolicy(model, cfg, norm, noise_scale=scale)


def test_commanded_labels_take_the_last_commanded_anchor_as_proprioception(parts):
    import dataclasses

    from rev_core.policy import Observation
    model, cfg, norm, demo = parts

    def first_segments(labels, offset):
        pol = RevPolicy(model, dataclasses.replace(cfg, labels=labels), norm, seed=0)
        pol.reset(demo.tcp[0], demo.gripper[0])
        pol.step(_obs(pol, demo))
        lagging = pol.history[-1][:7].copy()
        lagging[:3] -= offset  # the measured arm lags the command
        return pol.step(Observation(demo.images[0], lagging, 0.0)).anchors
    np.testing.assert_array_equal(first_segments('commanded', 0.0), first_segments('commanded', 0.03))
    assert not np.array_equal(first_segments('measured', 0.0), first_segments('measured', 0.03))


def test_guarded_slots_cover_the_slots_around_every_gripper_change():
    from rev_core.policy import guarded_slots
    grip = [0, 0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 0]  # closes at slot 5, opens at slot 9
    np.testing.assert_array_equal(np.flatnonzero(guarded_slots(grip, 2, 1)), [3, 4, 5, 7, 8, 9])
    np.testing.assert_array_equal(np.flatnonzero(guarded_slots(grip, 3, 3)), [2, 3, 4, 5, 6, 7, 8, 9, 10, 11])
    assert not guarded_slots(grip, 0, 0).any() and not guarded_slots([1] * 6, 3, 3).any()
    assert guarded_slots([1, 0, 0, 0], 5, 1).tolist() == [True, True, False, False]  # clipped at slot 0


def _tpp_peaked_at(pol, slot):
    import torch

    class Peaked(torch.nn.Module):
        def forward(self, hist, split, point, feat):  # best at `slot`, then its neighbours
            return -torch.abs(torch.arange(pol.n1, dtype=torch.float32) - slot)[None]
    pol.model.tpp = Peaked()


@pytest.mark.parametrize('batched', [True, False])
def test_gripper_guard_moves_the_slot_off_a_grasp_and_falls_back_when_nothing_is_free(parts, monkeypatch, batched):
    import copy
    model, cfg, norm, demo = parts
    k_of = {}
    for guard, blocked in (((1, 1), [2, 3]), ((1, 1), list(range(N1))), (None, [2, 3])):
        pol = RevPolicy(copy.deepcopy(model), cfg, norm, gripper_guard=guard, batched_guard=batched)
        pol.reset(demo.tcp[0], demo.gripper[0])
        _tpp_peaked_at(pol, 3)
        mask = np.isin(np.arange(N1), blocked)
        monkeypatch.setattr(pol, '_guard', lambda plan, mask=mask: mask)
        pol.set_referring_point([0.3, 0.0, 0.3])
        pol.step(_obs(pol, demo))
        k_of[(guard, len(blocked))] = pol.k
    assert k_of[((1, 1), 2)] == 4  # 3 and 2 are guarded: the best free slot
    assert k_of[((1, 1), N1)] == 3  # no free slot: the paper's argmax
    assert k_of[(None, 2)] == 3


@pytest.mark.parametrize('guard_moves_the_slot', [False, True])
def test_the_batched_guard_plans_what_the_sequential_order_plans(parts, monkeypatch, guard_moves_the_slot):
    """One GDH batch (the guard's unsteered plan + the plan through the unguarded slot) gives
    the slots, anchors and fine poses of sampling them one after the other, also when the guard
    moves the slot (the plan is sampled again from its own noise), and the noise after the step
    is the same too (the next steps plan the same)."""
    import copy
    model, cfg, norm, demo = parts
    out = {}
    for batched in (False, True):
        pol = RevPolicy(copy.deepcopy(model), cfg, norm, gripper_guard=(1, 1), batched_guard=batched, seed=3)
        pol.reset(demo.tcp[0], demo.gripper[0])
        pol.step(_obs(pol, demo))
        _tpp_peaked_at(pol, 3)
        if guard_moves_the_slot:
            monkeypatch.setattr(pol, '_guard', lambda plan: np.isin(np.arange(N1), [3]))
        pol.set_referring_points([[0.3, 0.0, 0.3], [0.32, 0.05, 0.25]])
        first = pol.step(_obs(pol, demo))
        second = pol.step(_obs(pol, demo))
        out[batched] = (list(pol.ks), first, second, pol.guard_resamples)
    (ks_a, first_a, second_a, _), (ks_b, first_b, second_b, resamples) = out[False], out[True]
    assert ks_a == ks_b == ([2, 4] if guard_moves_the_slot else [3, 4])  # i = 1; the TPP peaks at 3
    assert resamples == int(guard_moves_the_slot)
    for a, b in ((first_a, first_b), (second_a, second_b)):
        np.testing.assert_allclose(a.anchors, b.anchors, atol=1e-5)
        np.testing.assert_allclose(a.poses, b.poses, atol=1e-5)


def test_gripper_guard_reads_the_unsteered_plan_and_off_means_none(parts):
    model, cfg, norm, demo = parts
    pol = RevPolicy(model, cfg, norm, gripper_guard=(0, 0))
    assert pol.gripper_guard is None
    with pytest.raises(ValueError, match='gripper_guard'):
        RevPolicy(model, cfg, norm, gripper_guard=(3, -2))
    pol = RevPolicy(model, cfg, norm, gripper_guard=(N1, N1))  # every slot near any change
    pol.reset(demo.tcp[0], demo.gripper[0])
    import torch
    with torch.inference_mode():
        feat = pol._encode(_obs(pol, demo))
        guarded = pol._guarded_slots(feat)
    assert guarded.shape == (N1,) and guarded.dtype == bool
    # the plan's gripper column decides: all guarded if it changes anywhere, none if constant
    assert guarded.all() or not guarded.any()


def test_gripper_guard_default_is_the_checkpoints_and_the_node_passes_it_through(parts):
    import dataclasses

    from rev_ros.nodes.policy_config import PolicyNodeConfig, gripper_guard_of
    model, cfg, norm, _ = parts
    assert RevPolicy(model, cfg, norm).gripper_guard == tuple(cfg.slot_transformer.gripper_guard) == (4, 3)
    off = dataclasses.replace(cfg, slot_transformer=dataclasses.replace(cfg.slot_transformer, gripper_guard=[0, 0]))
    pol = RevPolicy(model, off, norm)
    assert pol.gripper_guard is None
    pol.gripper_guard = (2, 1)  # PlannerThread.configure sets it live
    assert pol.gripper_guard == (2, 1)
    pol.gripper_guard = 'checkpoint'
    assert pol.gripper_guard is None
    assert gripper_guard_of(PolicyNodeConfig()) == 'checkpoint'
    assert gripper_guard_of(PolicyNodeConfig(gripper_guard=[0, 0])) is None
    assert gripper_guard_of(PolicyNodeConfig(gripper_guard=[4, 1])) == (4, 1)


def test_any_camera_size_is_fitted_as_in_training(parts):
    """A 4:3 frame reaches the encoder as its centre square resized (rev_core.frame_fit), the
    same tensor the training set builds from that frame; a square one as before."""
    import dataclasses

    import torch

    from rev_core.dataset import TrainingSet
    from rev_core.encoder import resize_images
    pol, demo = _policy(parts)
    wide = np.random.default_rng(1).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    obs = _obs(pol, demo)
    obs.image = wide
    got = pol._encoder_input(obs).cpu()
    assert torch.equal(got, resize_images(wide[None, :, 8:56], pol.cfg.encoder.image_size))
    wide_demo = dataclasses.replace(demo, images=np.repeat(wide[None], len(demo.image_times), axis=0))
    data = TrainingSet([wide_demo], pol.cfg, normalizer=parts[2])
    assert torch.equal(data.images[:1], got)
    obs.image = np.ascontiguousarray(wide[:, 8:56])
    assert torch.equal(pol._encoder_input(obs).cpu(), got)
