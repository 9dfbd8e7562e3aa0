"""Small network blocks shared by the heads: sinusoidal embeddings and a pre-norm encoder."""
import math

import torch
from torch import nn

from rev_core.config import TransformerConfig


def sinusoidal_embedding(positions: torch.Tensor, dim: int) -> torch.Tensor:
    """Transformer sinusoidal embedding.

    Args:
        positions: (...,) integer or float positions.
        dim: embedding width (even).

    Returns:
        (..., dim) float32.
    """
    half = dim // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32) / max(half - 1, 1))
    angles = positions.float()[..., None] * freqs.to(positions.device)  # (..., half)
    return torch.cat([angles.sin(), angles.cos()], dim=-1)


class TimestepEmbedding(nn.Module):
    """Diffusion step t -> (B, width) through a sinusoid and a 2-layer MLP.

    Args:
        width: output width.
    """

    def __init__(self, width: int):
        super().__init__()
        self.width = width
        self.mlp = nn.Sequential(nn.Linear(width, width), nn.SiLU(), nn.Linear(width, width))

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        return self.mlp(sinusoidal_embedding(t, self.width))  # (B, width)


def make_encoder(cfg: TransformerConfig) -> nn.TransformerEncoder:
    """Pre-norm batch-first transformer encoder of `cfg.layers` layers."""
    layer = nn.TransformerEncoderLayer(cfg.width, cfg.heads, cfg.ff_mult * cfg.width, cfg.dropout,
                                       activation='gelu', batch_first=True, norm_first=True)
    return nn.TransformerEncoder(layer, cfg.layers, enable_nested_tensor=False)


class SequenceDenoiser(nn.Module):
    """Transformer denoiser over a fixed-length action sequence with condition tokens.

    Each sequence token is [z_t (D), known-mask (D)] projected to the width plus a learned
    position embedding; condition tokens (B, C, width) are prepended and the outputs of the
    sequence tokens are projected back to D.

    Args:
        cfg: transformer size.
        seq_len: L.
        action_dim: D.
    """

    def __init__(self, cfg: TransformerConfig, seq_len: int, action_dim: int):
        super().__init__()
        self.seq_len = seq_len
        self.inp = nn.Linear(2 * action_dim, cfg.width)
        self.pos = nn.Parameter(torch.randn(1, seq_len, cfg.width) * 0.02)
        self.time = TimestepEmbedding(cfg.width)
        self.encoder = make_encoder(cfg)
        self.norm = nn.LayerNorm(cfg.width)
        self.out = nn.Linear(cfg.width, action_dim)

    def forward(self, z: torch.Tensor, mask: torch.Tensor, t: torch.Tensor,
                cond: torch.Tensor) -> torch.Tensor:
        """Predict x0 or epsilon.

        Args:
            z: (B, L, D) noisy sequence (known entries already inpainted).
            mask: (B, L, D) known mask in {0, 1}.
            t: (B,) long diffusion step.
            cond: (B, C, width) condition tokens.

        Returns:
            (B, L, D) prediction.
        """
        x = self.inp(torch.cat([z, mask.to(z.dtype)], dim=-1)) + self.pos  # (B, L, W)
        tokens = torch.cat([self.time(t)[:, None], cond, x], dim=1)  # (B, 1 + C + L, W)
        h = self.norm(self.encoder(tokens))
        return self.out(h[:, -self.seq_len:])  # (B, L, D)
