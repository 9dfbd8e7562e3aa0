"""Noise schedule and DDIM inpainting exactness for M_GDH, M_LDH and M'_GDH."""
import numpy as np
import pytest
import torch

from rev_core.config import DiffusionConfig, GlobalHeadConfig
from rev_core.diffusion import NoiseSchedule, ddim_sample, make_alphas_cumprod
from rev_core.global_head import GlobalHead
from rev_core.masks import gdh_mask, gdh_referring_mask, ldh_mask


@pytest.mark.parametrize('schedule', ['squaredcos', 'linear'])
def test_schedule_decreasing_in_unit_interval(schedule):
    a = make_alphas_cumprod(100, schedule)
    assert a.shape == (100,) and torch.all(a[1:] < a[:-1]) and 0 < a[-1] < a[0] < 1


def test_ddim_timesteps_descend_to_zero():
    ts = NoiseSchedule(DiffusionConfig(train_steps=100)).ddim_timesteps(10)
    assert ts[0] == 99 and ts[-1] == 0 and len(ts) == 10 and ts == sorted(ts, reverse=True)


def _random_head(n1):
    torch.manual_seed(0)
    head = GlobalHead(GlobalHeadConfig(width=32, layers=1, heads=4), n1, 16).eval()
    feat = torch.randn(1, 16)
    return head, feat


MASKS = {
    'gdh': lambda: gdh_mask(4, 12),
    'ldh': lambda: ldh_mask(12),
    'gdh_referring': lambda: gdh_referring_mask(4, 9, 12),
}


@pytest.mark.parametrize('context', ['clean', 'noised'])
@pytest.mark.parametrize('prediction', ['sample', 'epsilon'])
@pytest.mark.parametrize('which', sorted(MASKS))
def test_inpainting_is_exact(which, prediction, context):
    mask_np = MASKS[which]()
    head, feat = _random_head(12)
    rng = np.random.default_rng(1)
    known = torch.as_tensor(rng.normal(size=(1, 12, 8)) * 0.7, dtype=torch.float32)
    mask = torch.as_tensor(mask_np)[None].bool()
    sched = NoiseSchedule(DiffusionConfig(train_steps=50, ddim_steps=6, prediction=prediction,
                                          inpaint_context=context))

    def denoise(z, t):
        return head(z, mask, t, feat)
    out = ddim_sample(denoise, sched, known, mask, 6, torch.Generator().manual_seed(3))
    assert torch.equal(out[mask], known[mask])  # bit-exact
    assert torch.all(torch.isfinite(out))
    assert not torch.allclose(out[~mask], known[~mask])  # free entries are generated
    if which == 'gdh_referring':
        # translation of anchor 9 fixed, its rotation left free
        assert torch.equal(out[0, 9, :3], known[0, 9, :3])
        assert torch.all(out[0, 9, 3:7] != known[0, 9, 3:7])


def test_add_noise_statistics():
    sched = NoiseSchedule(DiffusionConfig(train_steps=100))
    x0 = torch.ones(20000, 1)
    t = torch.full((20000,), 99)
    xt = sched.add_noise(x0, torch.randn_like(x0), t)
    assert abs(float(xt.std()) - 1.0) < 0.05 and abs(float(xt.mean())) < 0.05


def test_ldh_residual_round_trip_and_exact_chord_ends():
    from rev_core.local_head import chord, from_residual, to_residual
    pair = torch.randn(3, 2, 8)
    line = chord(pair, 9)
    assert torch.equal(line[:, 0], pair[:, 0]) and torch.equal(line[:, -1], pair[:, 1])
    seg = torch.randn(3, 9, 8)
    seg[:, 0], seg[:, -1] = pair[:, 0], pair[:, 1]
    res = to_residual(seg, pair, 10.0)
    assert torch.all(res[:, [0, -1]] == 0)
    torch.testing.assert_close(from_residual(res, pair, 10.0), seg)
    assert to_residual(seg, pair, 0.0) is seg


def test_noise_scale_zero_is_deterministic_and_keeps_inpainting_exact():
    head, feat = _random_head(12)
    mask = torch.as_tensor(gdh_mask(4, 12))[None].bool()
    known = torch.as_tensor(np.random.default_rng(2).normal(size=(1, 12, 8)) * 0.7, dtype=torch.float32)
    sched = NoiseSchedule(DiffusionConfig(train_steps=50, ddim_steps=6))

    def denoise(z, t):
        return head(z, mask, t, feat)

    def sample(seed, scale):
        return ddim_sample(denoise, sched, known, mask, 6, torch.Generator().manual_seed(seed), noise_scale=scale)
    assert torch.equal(sample(1, 0.0), sample(2, 0.0))  # no noise: the generator no longer matters
    assert not torch.equal(sample(1, 1.0), sample(2, 1.0))
    cooled = sample(1, 0.5)
    assert torch.equal(cooled[mask], known[mask])
    # a cooler start stays between the noiseless and the trained sample
    d_cool = (cooled - sample(1, 0.0)).abs().mean()
    d_full = (sample(1, 1.0) - sample(1, 0.0)).abs().mean()
    assert d_cool < d_full
