"""`dp_concat`: a Diffusion-Policy-style baseline with the referring point concatenated.

One diffusion head predicts a chunk of H fine actions from the current pose, conditioned on
the same observation encoder as ReV, the episode step and the referring point (the paper's
protocol for its ACT / DP3 / CDP baselines). The policy executes the first N2 - 1 actions
of every chunk and re-plans (a sliding window); H = 2 (N2 - 1) + 1 by default:

    fine index   c0   c0+1 ... c0+N2-1   ...   c0+H-1       c0 = j (N2 - 1), j = chunk step
    chunk        [0]  [1]  ... [N2-1]    ...   [H-1]
                 known |<-- executed -->|<-- predicted, not executed -->|

Entry 0 (the current pose) is inpainted. The head denoises the chunk in normalised units,
absolute (`chunk: absolute`, the default since the first pick_place run) or as the pose residual
(chunk - chunk[0]) * delta_scale (`chunk: residual`; the gripper stays absolute). Residual
chunks compound the tracking lag: the demonstrations are measured poses, so commanding them
leaves the arm behind, and each chunk starts from where the arm is rather than where the
demonstration was at that step (the first 8000-step pick_place run never reached the cube).
The condition tokens are [observation, step j, point]; the point token
is built from (normalised point, 1) or (0, 0, 0, 0) when no point is given, so the same
network also runs unconditioned (the `guided` baseline uses that mode).

Training reuses ReV's data recipe (`rev_core.recipe.apply_recipe`: a perturbed anchor blended
with the 7th-order smoothstep); the chunk step j is drawn uniformly over 0 .. N1 - 2 and the
point is given whenever the sample has one (also once the chunk has passed it, as it is at
inference, where the point stays set for the whole episode).
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from rev_core import actions as A
from rev_core.config import RevConfig
from rev_core.dataset import TrainingSet
from rev_core.diffusion import NoiseSchedule, inpaint
from rev_core.encoder import input_keys, make_encoder
from rev_core.layers import SequenceDenoiser, sinusoidal_embedding
from rev_core.model import LOSS_TOTAL, masked_mse
from rev_core.recipe import apply_recipe

METHOD_FILE = 'method.json'
DP_CONCAT = 'dp_concat'
CHUNK, CHUNK_STEP = 'chunk', 'chunk_step'
LOSS_DP = 'mse_dp'
DELTA_SCALE = 1.0  # chunk pose residuals span ~ +-3 normalised units already
POINT_TOKEN_DIM = 4  # normalised point (3) + presence flag (1)


def chunk_horizon(n2: int) -> int:
    """Default chunk length H = 2 (N2 - 1) + 1 fine actions."""
    return 2 * (n2 - 1) + 1


CHUNK_ABSOLUTE, CHUNK_RESIDUAL = 'absolute', 'residual'


def method_info(cfg: RevConfig) -> dict:
    """The `method.json` of a new dp_concat checkpoint (chunk length, parameterisation, residual scale)."""
    return {'method': DP_CONCAT, 'horizon': chunk_horizon(cfg.trajectory.n2), 'chunk': CHUNK_ABSOLUTE,
            'delta_scale': DELTA_SCALE}


def chunk_at(fine: np.ndarray, start: int, horizon: int) -> np.ndarray:
    """(H, 8) fine[start : start + H], padded with the last action past the end."""
    idx = np.minimum(np.arange(start, start + horizon), len(fine) - 1)
    return fine[idx]


def point_token(point: torch.Tensor | None, has: torch.Tensor) -> torch.Tensor:
    """(B, 4) [normalised point * has, has]; point (B, 3) or None, has (B,) bool."""
    h = has.to(torch.float32)[:, None]
    p = torch.zeros(h.shape[0], 3) if point is None else point.to(torch.float32)
    return torch.cat([p * h, h], dim=-1)


class DpModel(nn.Module):
    """Encoder + one chunk denoiser (sized like ReV's global head).

    Args:
        cfg: the RevConfig (encoder, global_head sizes, diffusion, trajectory).
        horizon: chunk length H.
        delta_scale: the head denoises (chunk - chunk[0]) * delta_scale.
    """

    def __init__(self, cfg: RevConfig, horizon: int | None = None, delta_scale: float = DELTA_SCALE,
                 chunk: str = CHUNK_ABSOLUTE):
        super().__init__()
        if chunk not in (CHUNK_ABSOLUTE, CHUNK_RESIDUAL):
            raise ValueError(f'chunk must be {CHUNK_ABSOLUTE!r} or {CHUNK_RESIDUAL!r}, got {chunk!r}')
        self.cfg = cfg
        self.horizon = horizon or chunk_horizon(cfg.trajectory.n2)
        self.delta_scale = float(delta_scale)
        self.absolute = chunk == CHUNK_ABSOLUTE
        width, f = cfg.global_head.width, cfg.encoder.feature_dim
        self.encoder = make_encoder(cfg.encoder)
        self.obs = nn.Linear(f, width)
        self.point = nn.Sequential(nn.Linear(POINT_TOKEN_DIM, width), nn.SiLU(), nn.Linear(width, width))
        self.step = nn.Linear(width, width)
        self.denoiser = SequenceDenoiser(cfg.global_head, self.horizon, A.ACTION_DIM)
        self.schedule = NoiseSchedule(cfg.diffusion)

    def condition(self, feat, step, point_tok) -> torch.Tensor:
        """(B, 3, W) condition tokens from features (B, F), step j (B,) and point token (B, 4)."""
        width = self.obs.out_features
        s = self.step(sinusoidal_embedding(step, width))
        return torch.stack([self.obs(feat), s, self.point(point_tok)], dim=1)

    def known_mask(self, batch: int) -> torch.Tensor:
        """(B, H, 8) bool: entry 0 (the current pose) is known."""
        m = torch.zeros(batch, self.horizon, A.ACTION_DIM, dtype=torch.bool)
        m[:, 0] = True
        return m

    def to_delta(self, chunk: torch.Tensor) -> torch.Tensor:
        """(B, H, 8) normalised chunk -> what the head denoises (itself, or the scaled pose residual)."""
        if self.absolute:
            return chunk
        out = chunk.clone()
        out[..., A.POSE] = (chunk[..., A.POSE] - chunk[:, :1, A.POSE]) * self.delta_scale
        return out

    def from_delta(self, delta: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
        """Inverse of to_delta given the (B, 8) normalised start action."""
        if self.absolute:
            return delta
        out = delta.clone()
        out[..., A.POSE] = start[:, None, A.POSE] + delta[..., A.POSE] / self.delta_scale
        return out

    def compute_loss(self, batch: dict) -> dict:
        """Diffusion MSE on the unknown chunk entries of one `DpTrainingSet` batch."""
        b = batch[CHUNK].shape[0]
        feat = self.encoder(batch[input_keys(self.cfg.encoder)[0]], batch[A.OBS_PROPRIO])
        cond = self.condition(feat, batch[CHUNK_STEP], point_token(batch[A.REF_POINT], batch[A.HAS_REF]))
        x0 = self.to_delta(batch[CHUNK])
        known = self.known_mask(b)
        noise = torch.randn_like(x0)
        t = torch.randint(0, self.schedule.train_steps, (b,))
        z = self.schedule.add_noise(x0, noise, t)
        z = inpaint(z, x0, known, self.schedule, t, self.cfg.diffusion.inpaint_context, noise)
        mse = masked_mse(self.denoiser(z, known, t, cond), self.schedule.target(x0, noise), known)
        return {LOSS_TOTAL: mse, LOSS_DP: mse.detach()}


class DpTrainingSet(TrainingSet):
    """ReV's preprocessed demonstrations, sampled as (observation, step, point, chunk).

    Args:
        demos, cfg, normalizer: as `TrainingSet`.
        horizon: chunk length H (default `chunk_horizon(n2)`).
    """

    def __init__(self, demos, cfg: RevConfig, normalizer=None, horizon: int | None = None):
        super().__init__(demos, cfg, normalizer)
        self.horizon = horizon or chunk_horizon(cfg.trajectory.n2)

    def sample_batch(self, rng: np.random.Generator, batch_size: int) -> dict:
        """dict: the encoder input (OBS_IMAGE (B, 3, S, S) uint8 or a cloud, as TrainingSet),
        OBS_PROPRIO (B, 8), CHUNK (B, H, 8), CHUNK_STEP (B,), REF_POINT (B, 3), HAS_REF (B,) bool;
        poses and point normalised."""
        n1, n2 = self.cfg.trajectory.n1, self.cfg.trajectory.n2
        rows = [self._sample_chunk(rng, n1, n2) for _ in range(batch_size)]
        chunks = self.normalizer.normalize(np.stack([r[0] for r in rows]))  # (B, H, 8)
        points = self.normalizer.normalize_point(np.stack([r[2] for r in rows]))
        return {
            input_keys(self.cfg.encoder)[0]: self._augment(rng, self.images[torch.as_tensor([r[3] for r in rows])]),
            A.OBS_PROPRIO: torch.as_tensor(chunks[:, 0], dtype=torch.float32),
            CHUNK: torch.as_tensor(chunks, dtype=torch.float32),
            CHUNK_STEP: torch.as_tensor([r[1] for r in rows], dtype=torch.long),
            A.REF_POINT: torch.as_tensor(points, dtype=torch.float32),
            A.HAS_REF: torch.as_tensor([r[4] for r in rows], dtype=torch.bool),
        }

    def _sample_chunk(self, rng, n1, n2):
        d = int(rng.integers(len(self.fine)))
        fine, _, k, point = apply_recipe(rng, self.fine[d], n1, n2, self.cfg.recipe)
        j = int(rng.integers(n1 - 1))
        chunk = chunk_at(fine, j * (n2 - 1), self.horizon)
        return chunk, j, np.zeros(3) if point is None else point, self.anchor_image[d, j], k is not None
