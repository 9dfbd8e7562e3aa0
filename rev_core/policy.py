"""RevPolicy: the closed-loop ReV policy object (paper section 3.2, appendix A).

Timing of one episode (N1 anchors, N2 fine actions per segment, 0-based)::

    step()        0          1          2               N1-2
    history      [a0]       [a0 a1]    [a0 a1 a2]  ... [a0 .. a_{N1-2}]
    TPP          k (once per referring point; again every `tpp_every` steps if set)
    GDH          z over N1 anchors, rows 0..i inpainted (+ x y z of anchor k)
    LDH          seg 0      seg 1      seg 2       ... seg N1-2
    executed     a0..a1     a1..a2     a2..a3          a_{N1-2}..a_{N1-1}   -> done
                 |N2 poses| streamed at 1/dt, last pose of segment i = first of i+1

    anchor slot   0    1   ...  i  | i+1 ... k ... N1-1
    GDH mask      ### ###  ### ### | ---     xyz    ---      (### known, --- generated)

A new or moved (> 1 cm) referring point resets the history to the pose observed at the
next step (i = 0) and re-runs TPP; None clears it. Known entries (history anchors, the
referring translation, segment end points) are copied into the physical output exactly.
Poses leave the policy with qw >= 0 (docs/INTERFACES.md).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from rev_core import actions as A
from rev_core.checkpoint import load_model
from rev_core.diffusion import ddim_sample
from rev_core.encoder import resize_images
from rev_core.interpolation import INTERPOLATORS
from rev_core.local_head import from_residual, to_residual
from rev_core.masks import gdh_mask, gdh_referring_mask, ldh_mask

POINT_MOVE_TOLERANCE_M = 0.01
INTERPOLATOR_LDH = 'ldh'


@dataclass
class Observation:
    """What the policy sees at one anchor step.

    Args:
        image: (H, W, 3) uint8 RGB.
        tcp_pose: (7,) measured pose x y z qx qy qz qw, m.
        gripper: gripper state in 0..1 (1 = closed; thresholded at 0.5).
    """

    image: np.ndarray
    tcp_pose: np.ndarray
    gripper: float


@dataclass
class Segment:
    """One commanded segment.

    Args:
        poses: (N2, 7) poses to stream at the control rate (qw >= 0).
        gripper: (N2,) binary gripper commands (1 = closed).
        i: index of the anchor the segment starts from.
        anchors: (N1, 8) anchor sequence predicted at this step.
        k: temporal position (slot) of the referring action, None without a point.
        timings: stage durations, ms.
    """

    poses: np.ndarray
    gripper: np.ndarray
    i: int
    anchors: np.ndarray
    k: int | None
    timings: dict = field(default_factory=dict)


class RevPolicy:
    """Closed-loop ReV policy.

    Args:
        model: trained RevModel (eval mode).
        cfg: its RevConfig.
        normalizer: its Normalizer.
        device: torch device.
        ddim_steps: DDIM steps (default cfg.diffusion.ddim_steps).
        tpp_every: re-run TPP every n steps (None: once per referring point).
        interpolator: 'ldh' or a baseline of `rev_core.interpolation` ('linear', 'cubic', 'min_snap').
        seed: seed of the sampler noise.
        num_threads: torch intra-op threads set on construction (None leaves torch's
            setting alone). Default 1: batch-1 steps are many small ops, and on a busy 2-core
            machine 2 threads gave p99 step times of seconds against ~35 ms with 1.
    """

    def __init__(self, model, cfg, normalizer, device='cpu', ddim_steps=None, tpp_every=None,
                 interpolator=INTERPOLATOR_LDH, seed=0, num_threads=1):
        if interpolator != INTERPOLATOR_LDH and interpolator not in INTERPOLATORS:
            raise ValueError(f'interpolator must be ldh or one of {sorted(INTERPOLATORS)}')
        if tpp_every is not None and tpp_every < 1:
            raise ValueError('tpp_every must be >= 1 or None')
        if num_threads is not None:
            torch.set_num_threads(num_threads)
        self.model, self.cfg, self.norm = model.to(device).eval(), cfg, normalizer
        self.device, self.interpolator, self.tpp_every = torch.device(device), interpolator, tpp_every
        self.ddim_steps = ddim_steps or cfg.diffusion.ddim_steps
        self.n1, self.n2 = cfg.trajectory.n1, cfg.trajectory.n2
        self.generator = torch.Generator().manual_seed(seed)
        self.tpp_calls = 0
        self.point, self.k = None, None
        self._history: list[np.ndarray] = []
        self._restart, self._tpp_pending, self._steps = False, False, 0

    @classmethod
    def from_checkpoint(cls, ckpt_dir, device='cpu', ddim_steps=None, tpp_every=None,
                        interpolator=INTERPOLATOR_LDH, seed=0, num_threads=1) -> 'RevPolicy':
        """Load the EMA weights of a checkpoint directory (CheckpointError if unusable)."""
        model, cfg, normalizer = load_model(ckpt_dir, ema=True)
        return cls(model, cfg, normalizer, device, ddim_steps, tpp_every, interpolator, seed, num_threads)

    # ----------------------------------------------------------------- state
    @property
    def i(self) -> int:
        """Index of the last anchor in the history (the next segment starts there)."""
        return len(self._history) - 1

    @property
    def history(self) -> np.ndarray:
        """(i + 1, 8) anchor history."""
        return np.stack(self._history)

    @property
    def done(self) -> bool:
        """True once the last anchor N1 - 1 has been reached."""
        return self.i >= self.n1 - 1

    def _action(self, tcp_pose, gripper) -> np.ndarray:
        a = A.make_action(np.asarray(tcp_pose, dtype=np.float64), np.asarray(gripper))
        a[A.ROT] = A.to_hemisphere(a[A.ROT], self.norm.quat_reference)
        return a

    def reset(self, tcp_pose7, gripper) -> None:
        """Start an episode: history = [current pose]; keeps a referring point (TPP re-runs)."""
        self._history = [self._action(tcp_pose7, gripper)]
        self._restart, self._steps = False, 0
        self._tpp_pending = self.point is not None

    def set_referring_point(self, p3) -> None:
        """Set, move or clear (None) the referring point, m in base_link.

        A new point, or one moved by more than 1 cm, restarts the anchor history from the
        pose observed at the next step and re-runs TPP; smaller moves are ignored.
        """
        if p3 is None:
            self.point, self.k, self._tpp_pending = None, None, False
            return
        p = np.asarray(p3, dtype=np.float64).reshape(3)
        if self.point is not None and np.linalg.norm(p - self.point) <= POINT_MOVE_TOLERANCE_M:
            return
        self.point, self.k = p, None
        self._restart, self._tpp_pending = True, True

    # ------------------------------------------------------------------ step
    def step(self, obs: Observation) -> Segment:
        """Plan and return the next segment (a hold segment once `done`)."""
        t_start = time.perf_counter()
        if self._restart or not self._history:
            self._history, self._restart, self._steps = [self._action(obs.tcp_pose, obs.gripper)], False, 0
        if self.done:
            return self._hold_segment()
        timings = {}
        with torch.inference_mode():
            feat = self._timed(timings, 'encode_ms', self._encode, obs)
            if self._tpp_due():
                self.k = self._timed(timings, 'tpp_ms', self._predict_slot, feat)
            anchors = self._timed(timings, 'gdh_ms', self._predict_anchors, feat)
            fine = self._timed(timings, 'interp_ms', self._interpolate, anchors, feat)
        self._history.append(anchors[self.i + 1].copy())
        self._steps += 1
        timings['total_ms'] = (time.perf_counter() - t_start) * 1e3
        return Segment(A.to_wire_quat_pose(fine[:, A.POSE]), fine[:, A.GRIPPER].copy(), self.i - 1,
                       self._wire(anchors), self.k, timings)

    @staticmethod
    def _timed(timings, key, fn, *args):
        t = time.perf_counter()
        out = fn(*args)
        timings[key] = (time.perf_counter() - t) * 1e3
        return out

    def _tpp_due(self) -> bool:
        if self.point is None or self.i >= self.n1 - 1:
            return False
        periodic = self.tpp_every is not None and self._steps % self.tpp_every == 0
        return self._tpp_pending or periodic

    def _encode(self, obs: Observation) -> torch.Tensor:
        img = resize_images(np.asarray(obs.image)[None], self.cfg.encoder.image_size).to(self.device)
        proprio = self._tensor(self.norm.normalize(self._action(obs.tcp_pose, obs.gripper)))[None]
        return self.model.encoder(img, proprio)  # (1, F)

    def _tensor(self, x) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)

    def _padded_history(self) -> np.ndarray:
        known = np.zeros((self.n1, A.ACTION_DIM))
        known[: self.i + 1] = self.history
        return known

    def _predict_slot(self, feat) -> int:
        hist = self._tensor(self.norm.normalize(self._padded_history()))[None]
        split = torch.tensor([self.i], device=self.device)
        point = self._tensor(self.norm.normalize_point(self.point))[None]
        self.tpp_calls += 1
        self._tpp_pending = False
        return int(self.model.tpp.predict(hist, split, point, feat)[0])

    def _gdh_known(self) -> tuple[np.ndarray, np.ndarray]:
        known = self._padded_history()
        if self.point is not None and self.k is not None and self.k > self.i:
            known[self.k, A.TRANS] = self.point
            return known, gdh_referring_mask(self.i, self.k, self.n1)
        return known, gdh_mask(self.i, self.n1)

    def _predict_anchors(self, feat) -> np.ndarray:
        known, mask = self._gdh_known()
        m = self._tensor(mask)[None].bool()

        def denoise(z, t):
            return self.model.gdh(z, m, t, feat)
        z = ddim_sample(denoise, self.model.schedule, self._tensor(self.norm.normalize(known))[None],
                        m, self.ddim_steps, self.generator)
        return self._to_physical(z[0], known, mask)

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
            return self.model.ldh(z, m, t, feat, pair, seg)
        z = ddim_sample(denoise, self.model.schedule, known_z, m, self.ddim_steps, self.generator)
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

    def _hold_segment(self) -> Segment:
        last = self._history[-1]
        fine = np.repeat(last[None], self.n2, axis=0)
        return Segment(A.to_wire_quat_pose(fine[:, A.POSE]), fine[:, A.GRIPPER].copy(), self.i,
                       self._wire(self._padded_history()), self.k, {'total_ms': 0.0})
