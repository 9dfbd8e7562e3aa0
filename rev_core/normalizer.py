"""Per-dimension action normalisation whose statistics travel with the checkpoint.

Translation and quaternion dimensions are fitted on the data ('minmax' maps the fitted range
to [-1, 1], 'meanstd' to zero mean / unit variance); the binary gripper is always mapped
0 -> -1, 1 -> +1. A floor on the scale keeps nearly constant dimensions from blowing up.
The quaternion hemisphere reference (see `rev_core.actions`) is stored here as well.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from rev_core.actions import ACTION_DIM, GRIPPER, ROT, TRANS, make_continuous, normalize_quat

MIN_SCALE_TRANS_M = 0.02
MIN_SCALE_ROT = 0.05


@dataclass
class Normalizer:
    """x_norm = (x - offset) / scale, per action dimension.

    Args:
        offset: (8,) offsets.
        scale: (8,) positive scales.
        quat_reference: (4,) xyzw quaternion defining the hemisphere of the data set.
        mode: 'minmax' or 'meanstd' (informational once fitted).
    """

    offset: np.ndarray
    scale: np.ndarray
    quat_reference: np.ndarray
    mode: str = 'minmax'

    @classmethod
    def fit(cls, actions: np.ndarray, mode: str = 'minmax') -> 'Normalizer':
        """Fit on actions already on one hemisphere.

        Args:
            actions: (M, 8) actions.
            mode: 'minmax' or 'meanstd'.

        Returns:
            the fitted Normalizer.
        """
        a = np.asarray(actions, dtype=np.float64).reshape(-1, ACTION_DIM)
        if mode == 'minmax':
            lo, hi = a.min(0), a.max(0)
            offset, scale = (lo + hi) / 2, (hi - lo) / 2
        elif mode == 'meanstd':
            offset, scale = a.mean(0), a.std(0)
        else:
            raise ValueError(f'unknown normalisation mode {mode!r}')
        scale[TRANS] = np.maximum(scale[TRANS], MIN_SCALE_TRANS_M)
        scale[ROT] = np.maximum(scale[ROT], MIN_SCALE_ROT)
        offset[GRIPPER], scale[GRIPPER] = 0.5, 0.5
        ref = normalize_quat(a[:, ROT].mean(0))
        return cls(offset, scale, ref, mode)

    @staticmethod
    def hemisphere_reference(quats: np.ndarray) -> np.ndarray:
        """A reference quaternion for a set of (M, 4) quaternions (sign-robust mean)."""
        q = make_continuous(np.asarray(quats).reshape(-1, 4))
        return normalize_quat(q.mean(0))

    def normalize(self, x):
        """(..., 8) physical -> normalised (numpy or torch, same type out)."""
        off, sc = self._stats_like(x)
        return (x - off) / sc

    def unnormalize(self, x):
        """(..., 8) normalised -> physical (numpy or torch, same type out)."""
        off, sc = self._stats_like(x)
        return x * sc + off

    def normalize_point(self, p):
        """(..., 3) translation in m -> normalised translation."""
        off, sc = self._stats_like(p)
        return (p - off[..., TRANS]) / sc[..., TRANS]

    def _stats_like(self, x):
        if isinstance(x, torch.Tensor):
            return (torch.as_tensor(self.offset, dtype=x.dtype, device=x.device),
                    torch.as_tensor(self.scale, dtype=x.dtype, device=x.device))
        return self.offset, self.scale

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {'mode': self.mode, 'offset': self.offset.tolist(), 'scale': self.scale.tolist(),
                'quat_reference': self.quat_reference.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> 'Normalizer':
        """Inverse of `to_dict`; raises KeyError/ValueError on malformed input."""
        offset = np.asarray(d['offset'], dtype=np.float64)
        scale = np.asarray(d['scale'], dtype=np.float64)
        ref = np.asarray(d['quat_reference'], dtype=np.float64)
        if offset.shape != (ACTION_DIM,) or scale.shape != (ACTION_DIM,) or ref.shape != (4,):
            raise ValueError('normalizer statistics have wrong shapes')
        if not np.all(scale > 0):
            raise ValueError('normalizer scales must be > 0')
        return cls(offset, scale, ref, d.get('mode', 'minmax'))

    def save(self, path: str | Path) -> None:
        """Write `to_dict()` as JSON."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2))

    @classmethod
    def load(cls, path: str | Path) -> 'Normalizer':
        """Read a JSON written by `save`."""
        return cls.from_dict(json.loads(Path(path).read_text()))
