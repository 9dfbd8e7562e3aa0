"""RevModel: observation encoder + GDH + LDH + TPP, and the training loss.

    L = L_CCE + alpha * (MSE_GDH + gamma * MSE_LDH)

* MSE is taken on what the heads regress (`DiffusionConfig.prediction`, default 'sample',
  i.e. x0: with few DDIM steps and minutes of CPU training x0 regression gave smoother
  anchors than epsilon), averaged over the UNKNOWN entries only: known entries are
  inpainted at inference, so the loss does not spend capacity on them.
* The GDH sees anchors 0..i (and, for samples with a referring action, the translation of
  anchor k) as inpainted context exactly as the sampler gives them (clean values + mask
  channel by default), so it learns to continue the history.
* One LDH segment index is drawn uniformly per sample; both its end points are inpainted.
  The LDH works on the residual from the anchors' chord (`LocalHeadConfig.residual_scale`).
* L_CCE is over the future slots (> i) of the samples that have a referring action.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from rev_core import actions as A
from rev_core.config import RevConfig
from rev_core.diffusion import NoiseSchedule, inpaint
from rev_core.encoder import input_keys, make_encoder
from rev_core.global_head import GlobalHead
from rev_core.local_head import LocalHead, to_residual
from rev_core.slot_transformer import SlotTransformer

LOSS_TOTAL, LOSS_CCE, LOSS_GDH, LOSS_LDH = 'loss', 'cce', 'mse_gdh', 'mse_ldh'


def history_mask(split: torch.Tensor, n1: int, ref_slot: torch.Tensor | None = None) -> torch.Tensor:
    """Batched M_GDH / M'_GDH.

    Args:
        split: (B,) long i.
        n1: anchors.
        ref_slot: (B,) long k, -1 where there is no referring action (None: none at all).

    Returns:
        (B, N1, 8) bool mask.
    """
    j = torch.arange(n1, device=split.device)[None]  # (1, N1)
    rows = (j <= split[:, None])[..., None].expand(-1, -1, A.ACTION_DIM).clone()  # (B, N1, 8)
    if ref_slot is not None:
        hit = (j == ref_slot[:, None]) & (ref_slot[:, None] >= 0)  # (B, N1)
        rows[..., A.TRANS] |= hit[..., None]
    return rows


def segment_mask(batch: int, n2: int) -> torch.Tensor:
    """(B, N2, 8) bool M_LDH."""
    m = torch.zeros(batch, n2, A.ACTION_DIM, dtype=torch.bool)
    m[:, 0] = m[:, -1] = True
    return m


def masked_mse(pred: torch.Tensor, target: torch.Tensor, known: torch.Tensor) -> torch.Tensor:
    """Mean squared error over the entries where known is False."""
    free = (~known).to(pred.dtype)
    return ((pred - target) ** 2 * free).sum() / free.sum().clamp(min=1.0)


class RevModel(nn.Module):
    """All trainable parts of ReV.

    Args:
        cfg: full configuration.
    """

    def __init__(self, cfg: RevConfig):
        super().__init__()
        self.cfg = cfg
        tr, f = cfg.trajectory, cfg.encoder.feature_dim
        self.encoder = make_encoder(cfg.encoder)
        self.gdh = GlobalHead(cfg.global_head, tr.n1, f)
        self.ldh = LocalHead(cfg.local_head, tr.n1, tr.n2, f)
        self.tpp = SlotTransformer(cfg.slot_transformer, tr.n1, f)
        self.schedule = NoiseSchedule(cfg.diffusion)

    def _noisy(self, x0, known):
        """Noise x0 at random steps and inpaint its known entries as the sampler does."""
        noise = torch.randn_like(x0)
        t = torch.randint(0, self.schedule.train_steps, (x0.shape[0],), device=x0.device)
        z = self.schedule.add_noise(x0, noise, t)
        z = inpaint(z, x0, known, self.schedule, t, self.cfg.diffusion.inpaint_context, noise)
        return z, t, self.schedule.target(x0, noise)

    def compute_loss(self, batch: dict) -> dict:
        """Training losses of one batch from `TrainingSet.sample_batch`.

        Returns:
            dict with LOSS_TOTAL (differentiable) and detached LOSS_CCE, LOSS_GDH, LOSS_LDH.
        """
        b, n1, n2 = batch[A.ANCHORS].shape[0], self.cfg.trajectory.n1, self.cfg.trajectory.n2
        obs_key, seg_key = input_keys(self.cfg.encoder)
        feats = self.encoder(torch.cat([batch[obs_key], batch[seg_key]]),
                             torch.cat([batch[A.OBS_PROPRIO], batch[A.SEG_PROPRIO]]))  # (2B, F)
        obs_f, seg_f = feats[:b], feats[b:]
        anchors, split = batch[A.ANCHORS], batch[A.SPLIT]
        known = history_mask(split, n1, batch[A.REF_SLOT])
        z, t, target = self._noisy(anchors, known)
        mse_gdh = masked_mse(self.gdh(z, known, t, obs_f), target, known)
        seg, s = batch[A.SEGMENT], batch[A.SEG_INDEX]
        pair = torch.stack([anchors[torch.arange(b), s], anchors[torch.arange(b), s + 1]], 1)  # (B, 2, 8)
        seg_known = segment_mask(b, n2)
        z, t, target = self._noisy(to_residual(seg, pair, self.cfg.local_head.residual_scale), seg_known)
        mse_ldh = masked_mse(self.ldh(z, seg_known, t, seg_f, pair, s), target, seg_known)
        cce = self._tpp_loss(batch, obs_f)
        tc = self.cfg.train
        total = cce + tc.alpha * (mse_gdh + tc.gamma * mse_ldh)
        return {LOSS_TOTAL: total, LOSS_CCE: cce.detach(), LOSS_GDH: mse_gdh.detach(),
                LOSS_LDH: mse_ldh.detach()}

    def _tpp_loss(self, batch, obs_f):
        has = batch[A.HAS_REF]
        if not bool(has.any()):
            return obs_f.sum() * 0.0
        logits = self.tpp(batch[A.ANCHORS][has], batch[A.SPLIT][has], batch[A.REF_POINT][has], obs_f[has])
        return F.cross_entropy(logits, batch[A.REF_SLOT][has])
