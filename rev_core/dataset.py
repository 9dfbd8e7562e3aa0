"""Demonstrations and fixed-length training samples.

Each demonstration is resampled once to the N fine actions of `rev_core.trajectory`, its
images are resized once to the model resolution (uint8 tensors) and every anchor j is
paired with the image nearest in time to it. `TrainingSet.sample_batch` then applies the
data recipe per sample and returns normalised tensors.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from rev_core import actions as A
from rev_core.config import RevConfig
from rev_core.encoder import resize_images
from rev_core.normalizer import Normalizer
from rev_core.recipe import apply_recipe
from rev_core.trajectory import anchor_indices, anchors_of, resample, resampled_times, segment_of


@dataclass
class Demonstration:
    """One recorded episode (docs/INTERFACES.md).

    Args:
        times: (T,) stamps of the poses, s, strictly increasing.
        tcp: (T, 7) tool-centre-point poses x y z qx qy qz qw in base_link.
        gripper: (T,) binary gripper command, 1 = closed.
        image_times: (K,) stamps of the images, s.
        images: (K, H, W, 3) uint8 RGB images.
    """

    times: np.ndarray
    tcp: np.ndarray
    gripper: np.ndarray
    image_times: np.ndarray
    images: np.ndarray

    def __post_init__(self):
        t, k = len(self.times), len(self.image_times)
        if self.tcp.shape != (t, 7) or np.shape(self.gripper) != (t,):
            raise ValueError(f'tcp must be ({t}, 7) and gripper ({t},)')
        if k < 1 or self.images.shape[0] != k or self.images.ndim != 4 or self.images.shape[-1] != 3:
            raise ValueError('images must be (K, H, W, 3) with K = len(image_times) >= 1')


def nearest_image(image_times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(M,) index of the image nearest in time to each of t (M,)."""
    d = np.abs(np.asarray(image_times)[None, :] - np.asarray(t)[:, None])
    return np.argmin(d, axis=1)


def fine_actions(demo: Demonstration, n: int, quat_reference: np.ndarray | None = None) -> np.ndarray:
    """(n, 8) resampled actions, quaternions on the reference's hemisphere."""
    fine = resample(demo.times, demo.tcp, demo.gripper, n)
    if quat_reference is not None and np.dot(fine[0, A.ROT], quat_reference) < 0:
        fine[:, A.ROT] = -fine[:, A.ROT]
    return fine


class TrainingSet:
    """Preprocessed demonstrations ready for batch sampling.

    Args:
        demos: demonstrations.
        cfg: full configuration.
        normalizer: statistics to use (fitted on the demos when None).
    """

    def __init__(self, demos: list[Demonstration], cfg: RevConfig, normalizer: Normalizer | None = None):
        if not demos:
            raise ValueError('need at least one demonstration')
        self.cfg = cfg
        tr = cfg.trajectory
        ref = (normalizer.quat_reference if normalizer is not None
               else Normalizer.hemisphere_reference(np.concatenate([d.tcp[:, 3:7] for d in demos])))
        self.fine = np.stack([fine_actions(d, tr.n, ref) for d in demos])  # (D, N, 8)
        self.normalizer = normalizer or Normalizer.fit(self.fine.reshape(-1, 8), cfg.normalization)
        self.normalizer.quat_reference = ref
        self.images, self.anchor_image = self._prepare_images(demos)

    def _prepare_images(self, demos):
        size, n = self.cfg.encoder.image_size, self.cfg.trajectory
        chunks, index, base = [], [], 0
        for d in demos:
            anchor_t = resampled_times(d.times, n.n)[anchor_indices(n.n1, n.n2)]
            index.append(base + nearest_image(d.image_times, anchor_t))  # (N1,)
            chunks.append(resize_images(d.images, size))
            base += len(d.images)
        return torch.cat(chunks), np.stack(index)  # (sum K, 3, S, S) uint8, (D, N1)

    def __len__(self) -> int:
        return len(self.fine)

    def sample_batch(self, rng: np.random.Generator, batch_size: int) -> dict:
        """Draw `batch_size` augmented samples.

        Returns:
            dict of tensors (keys in `rev_core.actions`): OBS_IMAGE / SEG_IMAGE (B, 3, S, S)
            uint8, OBS_PROPRIO / SEG_PROPRIO (B, 8), ANCHORS (B, N1, 8), SPLIT (B,),
            REF_SLOT (B,) (-1 when none), HAS_REF (B,) bool, REF_POINT (B, 3),
            SEGMENT (B, N2, 8), SEG_INDEX (B,); all poses normalised.
        """
        n1, n2 = self.cfg.trajectory.n1, self.cfg.trajectory.n2
        rows = [self._sample(rng, n1, n2) for _ in range(batch_size)]
        cols = {key: np.stack([r[key] for r in rows]) for key in rows[0]}
        norm = self.normalizer
        anchors = norm.normalize(cols[A.ANCHORS])
        segment = norm.normalize(cols[A.SEGMENT])
        b = np.arange(batch_size)
        out = {
            A.OBS_IMAGE: self.images[torch.as_tensor(cols['obs_img'])],
            A.SEG_IMAGE: self.images[torch.as_tensor(cols['seg_img'])],
            A.OBS_PROPRIO: anchors[b, cols[A.SPLIT]],
            A.SEG_PROPRIO: anchors[b, cols[A.SEG_INDEX]],
            A.ANCHORS: anchors, A.SEGMENT: segment,
            A.REF_POINT: norm.normalize_point(cols[A.REF_POINT]),
        }
        out = {k: (v if isinstance(v, torch.Tensor) else torch.as_tensor(v, dtype=torch.float32))
               for k, v in out.items()}
        for key in (A.SPLIT, A.REF_SLOT, A.SEG_INDEX):
            out[key] = torch.as_tensor(cols[key], dtype=torch.long)
        out[A.HAS_REF] = out[A.REF_SLOT] >= 0
        return out

    def _sample(self, rng, n1, n2) -> dict:
        d = int(rng.integers(len(self.fine)))
        fine, i, k, point = apply_recipe(rng, self.fine[d], n1, n2, self.cfg.recipe)
        s = int(rng.integers(n1 - 1))
        return {A.ANCHORS: anchors_of(fine, n1, n2), A.SEGMENT: segment_of(fine, s, n1, n2),
                A.SPLIT: i, A.SEG_INDEX: s, A.REF_SLOT: -1 if k is None else k,
                A.REF_POINT: np.zeros(3) if point is None else point,
                'obs_img': self.anchor_image[d, i], 'seg_img': self.anchor_image[d, s]}
