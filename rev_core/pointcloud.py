"""Depth image -> fixed-size point cloud in base_link (the DP3-style observation of the paper).

One function, `cloud_from_frame`, builds the cloud in training (from the bags' depth image,
camera info and /tf_static) and at inference (from the live depth stream), so both see the
same points::

    depth (H, W) m ──deproject (K, base_T_camera)──> (H*W, 3) points in base_link
        ──crop to the workspace box, drop z <= table_z + margin (the table plane)──> (P, 3)
        ──down-sample to exactly M points──> (M, 3) [+ (M, 3) colour in 0..1]

Down-sampling ('fps' or 'voxel'):
    fps     voxel grid (voxel_m) first, then farthest-point sampling started at the point
            nearest the box centre: deterministic, spatially even.
    voxel   one point per occupied voxel (the first in pixel order), then a random choice of M
            with a fixed seed: deterministic for the same depth image, cheaper than fps.
Fewer than M points are padded by repeating them in order (max-pooling ignores repeats); an
empty crop gives M copies of the box centre. Pure numpy; no torch, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SAMPLINGS = ('fps', 'voxel')
SAMPLING_SEED = 0


@dataclass
class DepthFrame:
    """One depth image with the camera it came from.

    Args:
        depth: (H, W) float depth along the optical axis, m (non-finite or <= 0 = no return).
        k: (3, 3) intrinsic matrix (fx, fy, cx, cy in px), optical frame x right, y down, z forward.
        base_T_camera: (4, 4) pose of the optical frame in base_link.
    """

    depth: np.ndarray
    k: np.ndarray
    base_T_camera: np.ndarray


@dataclass
class CloudSettings:
    """How a cloud is cropped and down-sampled (mirrors the point fields of EncoderConfig).

    Args:
        num_points: M, points per cloud.
        crop_min: (3,) lower corner of the workspace box in base_link, m.
        crop_max: (3,) upper corner, m.
        table_z: height of the table top in base_link, m.
        table_margin_m: points at most this far above the table top are removed, m.
        sampling: 'fps' or 'voxel'.
        voxel_m: voxel edge of the grid down-sampling, m.
        use_color: append the pixel colour (0..1) to each point.
    """

    num_points: int = 512
    crop_min: tuple = (0.0, -0.4, 0.0)
    crop_max: tuple = (0.6, 0.4, 0.4)
    table_z: float = 0.0
    table_margin_m: float = 0.004
    sampling: str = 'voxel'
    voxel_m: float = 0.005
    use_color: bool = False

    @classmethod
    def from_encoder(cls, enc) -> 'CloudSettings':
        """The settings held by a rev_core.config.EncoderConfig."""
        return cls(enc.num_points, tuple(enc.crop_min), tuple(enc.crop_max), enc.table_z,
                   enc.table_margin_m, enc.sampling, enc.voxel_m, enc.use_color)

    @property
    def channels(self) -> int:
        """3 (xyz) or 6 (xyz + rgb)."""
        return 6 if self.use_color else 3


def deproject(depth: np.ndarray, k: np.ndarray, base_T_camera: np.ndarray) -> np.ndarray:
    """Every pixel of a depth image as a point in base_link.

    Args:
        depth: (H, W) m.
        k: (3, 3) intrinsics.
        base_T_camera: (4, 4) optical-frame pose in base_link.

    Returns:
        (H*W, 3) points in pixel order (row-major); pixels without a return give NaN.
    """
    d = np.asarray(depth, dtype=np.float64)
    h, w = d.shape
    v, u = np.mgrid[0:h, 0:w]
    d = np.where(np.isfinite(d) & (d > 0), d, np.nan)
    x = (u - k[0, 2]) / k[0, 0] * d
    y = (v - k[1, 2]) / k[1, 1] * d
    pc = np.stack([x, y, d], axis=-1).reshape(-1, 3)
    return pc @ np.asarray(base_T_camera)[:3, :3].T + np.asarray(base_T_camera)[:3, 3]


def crop_mask(points: np.ndarray, s: CloudSettings) -> np.ndarray:
    """(P,) bool: inside the workspace box and above the table plane (NaN points are out)."""
    lo, hi = np.asarray(s.crop_min), np.asarray(s.crop_max)
    with np.errstate(invalid='ignore'):
        inside = np.all((points >= lo) & (points <= hi), axis=1)
        return inside & (points[:, 2] > s.table_z + s.table_margin_m)


def voxel_first(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """Indices of the first point (in input order) of every occupied voxel, ascending.

    Args:
        points: (P, 3) m.
        voxel_m: voxel edge, m.

    Returns:
        (V,) int indices into points.
    """
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    keys = np.floor(points / voxel_m).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first)


def farthest_point_sample(points: np.ndarray, m: int, start: int = 0) -> np.ndarray:
    """Greedy farthest-point sampling.

    Args:
        points: (P, 3), P >= m.
        m: samples.
        start: index of the first sample.

    Returns:
        (m,) int indices, each the point farthest from those chosen before it.
    """
    pts = np.asarray(points, dtype=np.float32)
    chosen = np.empty(m, dtype=np.int64)
    chosen[0] = start
    dist = np.sum((pts - pts[start]) ** 2, axis=1)
    for j in range(1, m):
        nxt = int(np.argmax(dist))
        chosen[j] = nxt
        np.minimum(dist, np.sum((pts - pts[nxt]) ** 2, axis=1), out=dist)
    return chosen


def downsample(points: np.ndarray, s: CloudSettings) -> np.ndarray:
    """Indices of exactly s.num_points points (see the module docstring).

    Args:
        points: (P, 3) cropped points.
        s: settings.

    Returns:
        (M,) int indices into points (P >= 1).
    """
    m = s.num_points
    cand = voxel_first(points, s.voxel_m)
    if len(cand) <= m:
        return np.resize(cand, m)
    if s.sampling == 'voxel':
        pick = np.random.default_rng(SAMPLING_SEED).choice(len(cand), m, replace=False)
        return cand[np.sort(pick)]
    centre = 0.5 * (np.asarray(s.crop_min) + np.asarray(s.crop_max))
    start = int(np.argmin(np.sum((points[cand] - centre) ** 2, axis=1)))
    return cand[farthest_point_sample(points[cand], m, start)]


def cloud_from_frame(frame: DepthFrame, s: CloudSettings, rgb: np.ndarray | None = None) -> np.ndarray:
    """The policy's point-cloud observation of one depth frame.

    Args:
        frame: depth image + camera.
        s: crop and sampling settings.
        rgb: (H, W, 3) uint8 colour aligned with the depth image (needed when s.use_color).

    Returns:
        (M, 3) float32 xyz in base_link (m), or (M, 6) with colour in 0..1 appended.
    """
    if s.sampling not in SAMPLINGS:
        raise ValueError(f'sampling must be one of {SAMPLINGS}, got {s.sampling!r}')
    pts = deproject(frame.depth, frame.k, frame.base_T_camera)
    keep = np.flatnonzero(crop_mask(pts, s))
    if len(keep) == 0:
        centre = 0.5 * (np.asarray(s.crop_min) + np.asarray(s.crop_max))
        return np.tile(np.concatenate([centre, np.zeros(s.channels - 3)]), (s.num_points, 1)).astype(np.float32)
    idx = keep[downsample(pts[keep], s)]
    cloud = pts[idx]
    if s.use_color:
        if rgb is None or np.shape(rgb)[:2] != np.shape(frame.depth):
            raise ValueError(f'use_color needs the colour image aligned with the depth image '
                             f'{np.shape(frame.depth)}, got {None if rgb is None else np.shape(rgb)[:2]}')
        colour = np.asarray(rgb).reshape(-1, 3)[idx] / 255.0
        cloud = np.concatenate([cloud, colour], axis=1)
    return cloud.astype(np.float32)
