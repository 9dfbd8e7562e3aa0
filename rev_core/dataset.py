"""Demonstrations and fixed-length training samples.

Each demonstration is resampled once to the N fine actions of `rev_core.trajectory`, every
anchor j is paired with the frame nearest in time to it, and the encoder input of those
frames only is prepared once: images resized to the model resolution (uint8), point clouds
built by `rev_core.pointcloud.cloud_from_frame` (the function the policy uses), or states.
`TrainingSet.sample_batch` then applies the data recipe per sample and returns normalised tensors.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from rev_core import actions as A
from rev_core.config import RevConfig
from rev_core.encoder import INPUT_KEYS
from rev_core.frame_fit import fit_images
from rev_core.normalizer import Normalizer
from rev_core.pointcloud import CloudSettings, DepthFrame, cloud_from_frame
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
        depth: (K, H, W) float32 depth images aligned with `images`, m, or None (needed by
            the 'points' encoder).
        camera_k: (3, 3) intrinsics of the depth images, or None.
        base_T_camera: (4, 4) optical-frame pose in base_link, or None.
        states: (K, state_dim) privileged simulator state per frame, or None (the 'state'
            diagnostic only).
    """

    times: np.ndarray
    tcp: np.ndarray
    gripper: np.ndarray
    image_times: np.ndarray
    images: np.ndarray
    depth: np.ndarray | None = None
    camera_k: np.ndarray | None = None
    base_T_camera: np.ndarray | None = None
    states: np.ndarray | None = None

    def __post_init__(self):
        t, k = len(self.times), len(self.image_times)
        if self.tcp.shape != (t, 7) or np.shape(self.gripper) != (t,):
            raise ValueError(f'tcp must be ({t}, 7) and gripper ({t},)')
        if k < 1 or self.images.shape[0] != k or self.images.ndim != 4 or self.images.shape[-1] != 3:
            raise ValueError('images must be (K, H, W, 3) with K = len(image_times) >= 1')
        if self.depth is not None:
            if np.shape(self.depth) != self.images.shape[:3]:
                raise ValueError(f'depth must be {self.images.shape[:3]}, got {np.shape(self.depth)}')
            if self.camera_k is None or self.base_T_camera is None:
                raise ValueError('depth needs camera_k and base_T_camera')
        if self.states is not None and len(self.states) != k:
            raise ValueError(f'states must have one row per image ({k}), got {len(self.states)}')

    def depth_frame(self, j: int) -> DepthFrame:
        """Frame j as a DepthFrame (ValueError when the demonstration has no depth)."""
        if self.depth is None or self.camera_k is None or self.base_T_camera is None:  # validated together
            raise ValueError('this demonstration holds no depth images (the points encoder needs them)')
        return DepthFrame(self.depth[j], self.camera_k, self.base_T_camera)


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
        self.images, self.anchor_image = self._prepare_inputs(demos)

    def _prepare_inputs(self, demos):
        """Encoder inputs of the frames nearest to the anchors, and their index per (demo, anchor).

        Returns:
            (F, ...) tensor ((F, 3, S, S) uint8 images, (F, M, 3|6) float32 clouds or
            (F, state_dim) float32 states) and a (D, N1) index into it.
        """
        n, kind = self.cfg.trajectory, self.cfg.encoder.type
        chunks, index, base = [], [], 0
        for d in demos:
            anchor_t = resampled_times(d.times, n.n)[anchor_indices(n.n1, n.n2)]
            frames, inverse = np.unique(nearest_image(d.image_times, anchor_t), return_inverse=True)
            index.append(base + inverse.reshape(-1))  # (N1,)
            chunks.append(self._frame_inputs(d, frames, kind))
            base += len(frames)
        return torch.cat(chunks), np.stack(index)

    def _frame_inputs(self, d: Demonstration, frames: np.ndarray, kind: str) -> torch.Tensor:
        if kind == 'rgb':
            return fit_images(d.images[frames], self.cfg.encoder.image_size)
        if kind == 'points':
            s = CloudSettings.from_encoder(self.cfg.encoder)
            return torch.as_tensor(np.stack([cloud_from_frame(d.depth_frame(j), s, d.images[j]) for j in frames]))
        if d.states is None:
            raise ValueError('the state encoder needs demonstrations with privileged states')
        return torch.as_tensor(np.asarray(d.states, np.float32)[frames])

    def __len__(self) -> int:
        return len(self.fine)

    def sample_batch(self, rng: np.random.Generator, batch_size: int) -> dict:
        """Draw `batch_size` augmented samples.

        Returns:
            dict of tensors (keys in `rev_core.actions` and `rev_core.encoder.INPUT_KEYS`):
            the encoder inputs (OBS_IMAGE / SEG_IMAGE (B, 3, S, S) uint8, or OBS_POINTS /
            SEG_POINTS (B, M, 3|6) float32, or OBS_STATE / SEG_STATE), OBS_PROPRIO / SEG_PROPRIO (B, 8),
            ANCHORS (B, N1, 8), SPLIT (B,), REF_SLOT (B,) (-1 when none), HAS_REF (B,) bool, REF_POINT (B, 3),
            SEGMENT (B, N2, 8), SEG_INDEX (B,); all poses normalised.
        """
        n1, n2 = self.cfg.trajectory.n1, self.cfg.trajectory.n2
        rows = [self._sample(rng, n1, n2) for _ in range(batch_size)]
        cols = {key: np.stack([r[key] for r in rows]) for key in rows[0]}
        norm = self.normalizer
        anchors = norm.normalize(cols[A.ANCHORS])
        segment = norm.normalize(cols[A.SEGMENT])
        b = np.arange(batch_size)
        obs_key, seg_key = INPUT_KEYS[self.cfg.encoder.type]
        out = {
            obs_key: self._augment(rng, self.images[torch.as_tensor(cols['obs_img'])]),
            seg_key: self._augment(rng, self.images[torch.as_tensor(cols['seg_img'])]),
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

    def _augment(self, rng, x: torch.Tensor) -> torch.Tensor:
        """Point jitter (Gaussian, point_jitter_m) on the xyz of training clouds; others unchanged."""
        sigma = self.cfg.encoder.point_jitter_m
        if self.cfg.encoder.type != 'points' or sigma <= 0:
            return x
        noise = torch.zeros_like(x)
        noise[..., :3] = torch.as_tensor(rng.normal(0.0, sigma, size=x[..., :3].shape), dtype=x.dtype)
        return x + noise

    def _sample(self, rng, n1, n2) -> dict:
        d = int(rng.integers(len(self.fine)))
        fine, i, k, point = apply_recipe(rng, self.fine[d], n1, n2, self.cfg.recipe)
        s = int(rng.integers(n1 - 1))
        return {A.ANCHORS: anchors_of(fine, n1, n2), A.SEGMENT: segment_of(fine, s, n1, n2),
                A.SPLIT: i, A.SEG_INDEX: s, A.REF_SLOT: -1 if k is None else k,
                A.REF_POINT: np.zeros(3) if point is None else point,
                'obs_img': self.anchor_image[d, i], 'seg_img': self.anchor_image[d, s]}
