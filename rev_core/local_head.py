"""Local diffusion head (LDH): densifies one anchor pair into N2 fine actions (paper eq. 2)."""
import torch
from torch import nn

from rev_core.actions import ACTION_DIM
from rev_core.config import LocalHeadConfig
from rev_core.layers import SequenceDenoiser


def chord(pair: torch.Tensor, n2: int) -> torch.Tensor:
    """Straight line between the anchors of each pair.

    Args:
        pair: (B, 2, D) start and end.
        n2: samples.

    Returns:
        (B, N2, D); row 0 equals pair[:, 0] and row N2-1 equals pair[:, 1] exactly.
    """
    u = torch.linspace(0.0, 1.0, n2, dtype=pair.dtype, device=pair.device)[None, :, None]  # (1, N2, 1)
    return (1 - u) * pair[:, :1] + u * pair[:, 1:]


def to_residual(segment: torch.Tensor, pair: torch.Tensor, scale: float) -> torch.Tensor:
    """(B, N2, D) what the LDH denoises: (segment - chord) * scale, or the segment if scale == 0."""
    return segment if scale == 0 else (segment - chord(pair, segment.shape[1])) * scale


def from_residual(residual: torch.Tensor, pair: torch.Tensor, scale: float) -> torch.Tensor:
    """Inverse of `to_residual`."""
    return residual if scale == 0 else chord(pair, residual.shape[1]) + residual / scale


class LocalHead(nn.Module):
    """f_LDH(A_i | O_i, a_i, a_{i+1}, i).

    Condition tokens: observation feature, learned embedding of the segment index i, and
    one token per anchor of the pair (the pair also inpaints the segment's end points).

    Args:
        cfg: transformer size.
        n1: number of anchors (segment indices 0 .. N1-2).
        n2: fine actions per segment.
        feature_dim: width of the observation feature.
    """

    def __init__(self, cfg: LocalHeadConfig, n1: int, n2: int, feature_dim: int):
        super().__init__()
        self.obs = nn.Linear(feature_dim, cfg.width)
        self.index = nn.Embedding(n1 - 1, cfg.width)
        self.pair = nn.Linear(ACTION_DIM, cfg.width)
        self.pair_pos = nn.Parameter(torch.randn(1, 2, cfg.width) * 0.02)
        self.denoiser = SequenceDenoiser(cfg, n2, ACTION_DIM)

    def forward(self, z, mask, t, obs_feature, pair, seg_index):
        """Predict for one segment.

        Args:
            z: (B, N2, 8) noisy segment.
            mask: (B, N2, 8) known mask (first and last rows).
            t: (B,) diffusion step.
            obs_feature: (B, F) observation feature at anchor i.
            pair: (B, 2, 8) normalised anchors i and i+1.
            seg_index: (B,) long segment index i.

        Returns:
            (B, N2, 8) prediction.
        """
        cond = torch.cat([self.obs(obs_feature)[:, None], self.index(seg_index)[:, None],
                          self.pair(pair) + self.pair_pos], dim=1)  # (B, 4, W)
        return self.denoiser(z, mask, t, cond)
