"""The sampling side of RevPolicy: GDH anchors and LDH (or interpolated) fine segments.

`HeadSampling` samples the global head over the N1 anchors (several inpainting problems in one
batch, each from its own initial noise) and the local head (or a baseline interpolator) between
two anchors, and maps the normalised samples back to physical actions with the known entries
copied exactly.
"""
from __future__ import annotations

import numpy as np
import torch

from rev_core import actions as A
from rev_core.diffusion import ddim_sample, initial_noise
from rev_core.interpolation import INTERPOLATORS
from rev_core.local_head import from_residual, to_residual
from rev_core.masks import ldh_mask
from rev_core.policy_inputs import PolicyInputs

INTERPOLATOR_LDH = 'ldh'


class HeadSampling(PolicyInputs):
    """GDH and LDH sampling of RevPolicy (`interpolator` picks the LDH or a baseline)."""

    interpolator: str

    def _sample_anchors(self, feat, known: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(N1, 8) physical anchors from the GDH, `known` (N1, 8) inpainted where `mask` is set."""
        return self._sample_batch(feat, [(known, mask)])[0]

    def _initial_noise(self) -> torch.Tensor:
        """(1, N1, 8) z_T of one GDH sample, drawn from the policy's generator."""
        return initial_noise(torch.empty((1, self.n1, A.ACTION_DIM), device=self.device), self.generator,
                             self.noise_scale)

    def _sample_batch(self, feat, problems, noise=None) -> list[np.ndarray]:
        """GDH samples of several (known (N1, 8), mask (N1, 8)) problems in one batch, each from
        its (1, N1, 8) `noise` (drawn now, in order, when None): a list of (N1, 8) physical anchors."""
        noise = [self._initial_noise() for _ in problems] if noise is None else noise
        m = torch.stack([self._tensor(mask) for _, mask in problems]).bool()
        known = torch.stack([self._tensor(self.norm.normalize(k)) for k, _ in problems])
        feats = feat.expand(len(problems), *feat.shape[1:])

        def denoise(z, t):
            return self._run('gdh', z, m, t, feats)
        z = ddim_sample(denoise, self.model.schedule, known, m, self.ddim_steps, initial=torch.cat(noise))
        return [self._to_physical(z[b], k, mask) for b, (k, mask) in enumerate(problems)]

    def _interpolate(self, anchors: np.ndarray, feat) -> np.ndarray:
        i = self.i
        if self.interpolator != INTERPOLATOR_LDH:
            return INTERPOLATORS[self.interpolator](anchors, i, self.n2)
        known = np.zeros((self.n2, A.ACTION_DIM))
        known[0], known[-1] = anchors[i], anchors[i + 1]
        mask = ldh_mask(self.n2)
        m = self._tensor(mask)[None].bool()
        pair = self._tensor(self.norm.normalize(known[[0, -1]]))[None]  # (1, 2, 8)
        seg, scale = torch.tensor([i], device=self.device), self.cfg.local_head.residual_scale
        known_z = to_residual(self._tensor(self.norm.normalize(known))[None], pair, scale)  # (1, N2, 8)

        def denoise(z, t):
            return self._run('ldh', z, m, t, feat, pair, seg)
        z = ddim_sample(denoise, self.model.schedule, known_z, m, self.ddim_steps, self.generator,
                        noise_scale=self.noise_scale)
        return self._to_physical(from_residual(z, pair, scale)[0], known, mask)

    def _to_physical(self, z: torch.Tensor, known: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Unnormalise, fix quaternions and gripper, then copy the known entries exactly."""
        x = self.norm.unnormalize(z.double().cpu().numpy())
        x[:, A.ROT] = A.to_hemisphere(x[:, A.ROT], self.norm.quat_reference)
        x[:, A.GRIPPER] = A.binarize_gripper(x[:, A.GRIPPER])
        return np.where(mask > 0, known, x)

    def _wire(self, anchors: np.ndarray) -> np.ndarray:
        out = anchors.copy()
        out[:, A.ROT] = A.to_wire_quat(out[:, A.ROT])
        return out
