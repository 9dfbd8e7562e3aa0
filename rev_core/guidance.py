"""Classifier-style guidance towards a referring point during DDIM (the paper's MPD row).

At every DDIM step the x0 estimate of the free entries is moved down the gradient of the
soft-minimum squared distance between its positions and the point,

    cost(P) = sum_t w_t |p_t - q|^2 / 2,   w = softmax(-|p_t - q|^2 / tau)  (w held constant),
    p_t <- p_t - scale * w_t (p_t - q),

a preconditioned gradient step in metres (scale 1 moves the nearest entry onto the point).
The step is taken in physical units and mapped back to the sampler's space by the caller's
`to_physical` / `from_physical` pair, so the guidance does not depend on the normaliser.
"""
from __future__ import annotations

import math
from typing import Callable

import torch

from rev_core.diffusion import DenoiseFn, NoiseSchedule, inpaint

SOFTMIN_TAU_M2 = 0.03 ** 2  # softmin temperature, m^2 (entries within ~3 cm share the pull)


def guidance_step(positions: torch.Tensor, point: torch.Tensor, scale: float,
                  tau: float = SOFTMIN_TAU_M2) -> torch.Tensor:
    """One guidance update of (B, L, 3) positions (m) towards point (3,) (m)."""
    diff = positions - point  # (B, L, 3)
    w = torch.softmax(-(diff ** 2).sum(-1) / tau, dim=-1)  # (B, L)
    return positions - scale * w[..., None] * diff


@torch.no_grad()
def guided_ddim_sample(denoise_fn: DenoiseFn, schedule: NoiseSchedule, known: torch.Tensor, mask: torch.Tensor,
                       steps: int, generator: torch.Generator | None, guide: Callable | None) -> torch.Tensor:
    """DDIM (eta = 0) with inpainting, like `rev_core.diffusion.ddim_sample`, plus `guide`.

    Args:
        denoise_fn, schedule, known, mask, steps, generator: as `ddim_sample`.
        guide: x0 (B, L, D) -> guided x0 (B, L, D), or None for plain DDIM.

    Returns:
        (B, L, D) sample with result[mask] == known[mask] exactly.
    """
    mask = mask.bool()
    z = torch.randn(known.shape, generator=generator, dtype=known.dtype, device=known.device)
    ts = schedule.ddim_timesteps(steps)
    abar = schedule.alphas_cumprod.tolist()
    context = schedule.cfg.inpaint_context
    for n, t in enumerate(ts):
        t_b = torch.full((known.shape[0],), t, dtype=torch.long, device=known.device)
        z = inpaint(z, known, mask, schedule, t_b, context)
        x0, eps = schedule.split_prediction(denoise_fn(z, t_b), z, abar[t])
        if guide is not None:
            x0 = torch.where(mask, x0, guide(x0))
        a_prev = abar[ts[n + 1]] if n + 1 < len(ts) else 1.0
        z = math.sqrt(a_prev) * x0 + math.sqrt(1.0 - a_prev) * eps
    return torch.where(mask, known, z)
