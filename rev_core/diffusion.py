"""DDPM noise schedule for training and a DDIM sampler with inpainting.

Inpainting (trajectory steering, paper eq. 4): before every denoiser call the known entries
of z_t are replaced, z_t = M * A_known' + (1 - M) * z_t, where A_known' is A_known itself
('clean' context) or A_known noised to the level of that step ('noised' context). After the
last step the known entries are replaced by A_known with `torch.where`, so every masked
entry of the result equals its known value bit for bit.
"""
from __future__ import annotations

import math
from typing import Callable

import torch

from rev_core.config import DiffusionConfig

# denoise_fn(z_t (B, L, D), t (B,) long) -> prediction (B, L, D)
DenoiseFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def make_alphas_cumprod(train_steps: int, schedule: str) -> torch.Tensor:
    """Cumulative signal rates alpha_bar_t, t = 0 .. T-1.

    Args:
        train_steps: T.
        schedule: 'squaredcos' (Nichol & Dhariwal 2021) or 'linear' (betas 1e-4 .. 2e-2).

    Returns:
        (T,) float64, decreasing, in (0, 1).
    """
    if schedule == 'squaredcos':
        def f(t):
            return math.cos((t / train_steps + 0.008) / 1.008 * math.pi / 2) ** 2
        betas = torch.tensor([min(1 - f(t + 1) / f(t), 0.999) for t in range(train_steps)],
                             dtype=torch.float64)
    elif schedule == 'linear':
        betas = torch.linspace(1e-4, 2e-2, train_steps, dtype=torch.float64)
    else:
        raise ValueError(f'unknown schedule {schedule!r}')
    return torch.cumprod(1.0 - betas, dim=0)


class NoiseSchedule:
    """Forward process q(x_t | x_0) and the DDIM reverse update.

    Args:
        cfg: diffusion configuration.
    """

    def __init__(self, cfg: DiffusionConfig):
        self.cfg = cfg
        self.alphas_cumprod = make_alphas_cumprod(cfg.train_steps, cfg.schedule)  # (T,)

    @property
    def train_steps(self) -> int:
        return self.cfg.train_steps

    def _abar(self, t: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        a = self.alphas_cumprod.to(like.device)[t].to(like.dtype)  # (B,)
        return a.view(-1, *([1] * (like.dim() - 1)))

    def add_noise(self, x0: torch.Tensor, noise: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """x_t = sqrt(abar_t) x0 + sqrt(1 - abar_t) noise; x0, noise (B, ...), t (B,) long."""
        a = self._abar(t, x0)
        return a.sqrt() * x0 + (1 - a).sqrt() * noise

    def target(self, x0: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """Regression target of the heads for the configured prediction type."""
        return x0 if self.cfg.prediction == 'sample' else noise

    def split_prediction(self, pred: torch.Tensor, x_t: torch.Tensor, abar: float):
        """(x0_hat, eps_hat) from a head output on x_t with signal rate abar (x0 clamped)."""
        sa, sb = math.sqrt(abar), math.sqrt(1.0 - abar)
        clip = self.cfg.clip_sample
        if self.cfg.prediction == 'sample':
            x0 = pred.clamp(-clip, clip)
            return x0, (x_t - sa * x0) / sb
        return ((x_t - sb * pred) / sa).clamp(-clip, clip), pred

    def ddim_timesteps(self, steps: int) -> list[int]:
        """Descending train-step indices visited by a `steps`-step DDIM run (ends at 0)."""
        if not 1 <= steps <= self.train_steps:
            raise ValueError(f'ddim steps must be in 1..{self.train_steps}, got {steps}')
        ts = torch.linspace(self.train_steps - 1, 0, steps).round().long().tolist()
        return list(dict.fromkeys(ts))


def inpaint(z, known, mask, schedule: NoiseSchedule, t, context: str, noise=None):
    """Replace the known entries of z_t (paper eq. 4).

    Args:
        z: (B, L, D) current sample.
        known: (B, L, D) known values (anything where mask == 0).
        mask: (B, L, D) bool, True = known.
        schedule: the noise schedule.
        t: (B,) long step of z.
        context: 'clean' or 'noised'.
        noise: (B, L, D) noise for the 'noised' context (drawn if None).

    Returns:
        (B, L, D) tensor.
    """
    if context == 'noised':
        noise = torch.randn_like(z) if noise is None else noise
        known = schedule.add_noise(known, noise, t)
    return torch.where(mask, known, z)


def initial_noise(like: torch.Tensor, generator: torch.Generator | None = None,
                  noise_scale: float = 1.0) -> torch.Tensor:
    """z_T ~ N(0, noise_scale^2) of the shape, dtype and device of `like`: what `ddim_sample`
    starts from when it is given no `initial`."""
    return noise_scale * torch.randn(like.shape, generator=generator, dtype=like.dtype, device=like.device)


@torch.no_grad()
def ddim_sample(denoise_fn: DenoiseFn, schedule: NoiseSchedule, known: torch.Tensor,
                mask: torch.Tensor, steps: int, generator: torch.Generator | None = None,
                context: str | None = None, noise_scale: float = 1.0,
                initial: torch.Tensor | None = None) -> torch.Tensor:
    """Deterministic DDIM (eta = 0) with inpainting of the known entries.

    Args:
        denoise_fn: head wrapper, (z_t (B, L, D), t (B,)) -> prediction (B, L, D).
        schedule: the noise schedule used in training.
        known: (B, L, D) known values.
        mask: (B, L, D) bool or {0, 1}; 1 = known.
        steps: number of DDIM steps.
        generator: random generator for the initial noise.
        context: 'clean' or 'noised' (default: the schedule's config).
        noise_scale: temperature of the initial noise z_T ~ N(0, noise_scale^2); 1 is the
            trained distribution, smaller values trade sample diversity for precision.
        initial: (B, L, D) z_T to start from (then `generator` and `noise_scale` are unused),
            e.g. from `initial_noise` drawn earlier, to sample items of one batch from the noise
            they would have had one at a time.

    Returns:
        (B, L, D) sample with result[mask] == known[mask] exactly.
    """
    context = context or schedule.cfg.inpaint_context
    mask = mask.bool()
    z = initial_noise(known, generator, noise_scale) if initial is None else initial
    ts = schedule.ddim_timesteps(steps)
    abar = schedule.alphas_cumprod.tolist()
    for n, t in enumerate(ts):
        t_b = torch.full((known.shape[0],), t, dtype=torch.long, device=known.device)
        z = inpaint(z, known, mask, schedule, t_b, context)
        x0, eps = schedule.split_prediction(denoise_fn(z, t_b), z, abar[t])
        a_prev = abar[ts[n + 1]] if n + 1 < len(ts) else 1.0
        z = math.sqrt(a_prev) * x0 + math.sqrt(1.0 - a_prev) * eps
    return torch.where(mask, known, z)
