"""Temporal-position prediction (TPP) over the T-P slots buffer (paper section 3.3).

Slots at step i (0-based; anchor 0 = pose at reset)::

    slot      0     1    ...   i   | i+1   i+2   ...  N1-1
    content   a0    a1   ...   ai  | ai    ai    ...  ai       (future padded with a_i)
    PE index  0     0    ...   0   | 1     2     ...  N1-1-i   (PE_1 shared, then PE_2 ..)

The PE index is the paper's PE_n with n = index + 1: history slots share PE_1 and padded
slot j gets PE_{1 + j - i}, increasing with the temporal distance into the future. A
transformer encoder sees [observation token, referring-point token, slot tokens] and one
logit per slot; k = argmax over slots > i.
"""
from __future__ import annotations

import torch
from torch import nn

from rev_core.actions import ACTION_DIM
from rev_core.config import SlotTransformerConfig
from rev_core.layers import make_encoder, sinusoidal_embedding


def build_slots(history: torch.Tensor, split: torch.Tensor) -> torch.Tensor:
    """Fill the slots buffer: anchors 0..i, then copies of anchor i.

    Args:
        history: (B, N1, D) anchors; rows after `split` are ignored.
        split: (B,) long index i of the last history anchor.

    Returns:
        (B, N1, D) slots.
    """
    n1 = history.shape[1]
    j = torch.arange(n1, device=history.device)[None]  # (1, N1)
    src = torch.minimum(j, split[:, None])  # (B, N1)
    return torch.gather(history, 1, src[..., None].expand(-1, -1, history.shape[-1]))


def slot_pe_index(split: torch.Tensor, n1: int) -> torch.Tensor:
    """(B, N1) long PE index: 0 for slots <= i, j - i for slots j > i."""
    j = torch.arange(n1, device=split.device)[None]
    return torch.clamp(j - split[:, None], min=0)


def future_slot_mask(split: torch.Tensor, n1: int) -> torch.Tensor:
    """(B, N1) bool, True for the slots a referring action may occupy (j > i)."""
    return torch.arange(n1, device=split.device)[None] > split[:, None]


class SlotTransformer(nn.Module):
    """TPP classifier over N1 slots.

    Args:
        cfg: transformer size and PE kind.
        n1: number of slots.
        feature_dim: width of the observation feature.
    """

    def __init__(self, cfg: SlotTransformerConfig, n1: int, feature_dim: int):
        super().__init__()
        self.n1, self.width = n1, cfg.width
        self.slot = nn.Linear(ACTION_DIM, cfg.width)
        self.point = nn.Linear(3, cfg.width)
        self.obs = nn.Linear(feature_dim, cfg.width)
        self.token_type = nn.Parameter(torch.randn(1, 3, cfg.width) * 0.02)  # obs, point, slot types
        self.learned_pe = nn.Embedding(n1, cfg.width) if cfg.slot_pe == 'learned' else None
        self.encoder = make_encoder(cfg)
        self.norm = nn.LayerNorm(cfg.width)
        self.logit = nn.Linear(cfg.width, 1)

    def pe(self, index: torch.Tensor) -> torch.Tensor:
        """(B, N1) PE indices -> (B, N1, W) embeddings."""
        if self.learned_pe is not None:
            return self.learned_pe(index)
        return sinusoidal_embedding(index, self.width)

    def forward(self, history, split, point, obs_feature):
        """Slot logits.

        Args:
            history: (B, N1, 8) normalised anchors (only 0..i used).
            split: (B,) long i.
            point: (B, 3) normalised referring point.
            obs_feature: (B, F) observation feature.

        Returns:
            (B, N1) logits; slots <= i are set to -inf.
        """
        slots = build_slots(history, split)  # (B, N1, 8)
        x = self.slot(slots) + self.pe(slot_pe_index(split, self.n1)) + self.token_type[:, 2:]
        head = torch.stack([self.obs(obs_feature) + self.token_type[0, 0],
                            self.point(point) + self.token_type[0, 1]], dim=1)  # (B, 2, W)
        h = self.norm(self.encoder(torch.cat([head, x], dim=1)))[:, 2:]  # (B, N1, W)
        logits = self.logit(h).squeeze(-1)
        return logits.masked_fill(~future_slot_mask(split, self.n1), float('-inf'))

    @torch.no_grad()
    def predict(self, history, split, point, obs_feature) -> torch.Tensor:
        """(B,) long k = argmax over slots > i."""
        return self.forward(history, split, point, obs_feature).argmax(dim=-1)
