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

Several referring points, in order (beyond the paper, which takes one per episode)::

    points      p1        p2        p3           (set_referring_points, in the order given)
    slots       k1   <    k2   <    k3           each k_j > i (after the executed history)
    GDH mask    translation of anchors k1, k2, k3 fixed to p1, p2, p3 (rotation, gripper free)

TPP assigns the slots one point at a time (skipping the slots `gripper_guard` keeps free
around the gripper changes of an unsteered plan, unless none is left): k1 = argmax over slots i < k <= N1 - m, then
k_j = argmax over k_{j-1} < k <= N1 - 1 - (m - j) (room is kept for the later points; with
more points than free slots the last ones stay unassigned, k = None, and do not steer). A point
whose anchor has entered the history (k_j <= i, its segment has been commanded) is *reached*:
it no longer constrains anything and only stays listed so that moves of it are recognised.

Replacing the list restarts the anchor history from the pose observed at the next step
(i = 0) and re-runs TPP, except when it is the same list moved a little: if every point
moved by at most `retarget_m` (5 cm), the translation constraints follow the points and the
slots and the history are kept (a tracked, moving point). None or [] clears the list.
Known entries (history anchors, the referring translations, segment end points) are copied
into the physical output exactly. Poses leave the policy with qw >= 0 (docs/INTERFACES.md).

RevPolicy keeps the episode (history, points, step); its bases hold the rest, each in its module:
`rev_core.policy_inputs` (Observation, network calls, encoder input), `rev_core.policy_heads`
(GDH and LDH sampling) and `rev_core.policy_slots` (TPP, slot choice, gripper guard).
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from rev_core import actions as A
from rev_core.checkpoint import load_model
from rev_core.interpolation import INTERPOLATORS
from rev_core.policy_heads import INTERPOLATOR_LDH
from rev_core.policy_inputs import Observation, PlanAborted
from rev_core.policy_slots import CHECKPOINT_GUARD, SlotPlanning, guarded_slots

__all__ = ['CHECKPOINT_GUARD', 'INTERPOLATOR_LDH', 'POINT_RETARGET_M', 'Observation', 'PlanAborted', 'RevPolicy',
           'Segment', 'guarded_slots']

POINT_RETARGET_M = 0.05  # moves up to this re-target the same slots; larger ones are new points


@dataclass
class Segment:
    """One commanded segment.

    Args:
        poses: (N2, 7) poses to stream at the control rate (qw >= 0).
        gripper: (N2,) binary gripper commands (1 = closed).
        i: index of the anchor the segment starts from.
        anchors: (N1, 8) anchor sequence predicted at this step.
        k: temporal position (slot) of the referring action, None without a point (with
            several points: the slot of the first one not yet reached).
        timings: stage durations, ms.
        points: (M, 3) referring points in order (m, base_link), reached ones included.
        ks: M slots (None where no slot is assigned), k_1 < k_2 < ...
    """

    poses: np.ndarray
    gripper: np.ndarray
    i: int
    anchors: np.ndarray
    k: int | None
    timings: dict = field(default_factory=dict)
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    ks: list = field(default_factory=list)

    @property
    def end_anchor(self) -> int:
        """Index of the anchor the segment ends at (i + 1)."""
        return self.i + 1


class RevPolicy(SlotPlanning):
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
        retarget_m: a point list moved by at most this much per point (m) since the last call
            keeps its slots and the history (a moving point); a larger move is a new list.
        noise_scale: temperature of the sampler's initial noise (1 = as trained; see
            `rev_core.diffusion.ddim_sample`).
        gripper_guard: (before, after) anchors: TPP places no referring anchor in the `before`
            slots ahead of a gripper change of the unsteered plan nor in the `after` slots from
            it on, so a referring point never bends a grasp or a release (beyond the paper; see
            `guarded_slots`). CHECKPOINT_GUARD (the default) takes the checkpoint's
            `slot_transformer.gripper_guard` ((4, 3); push's is (0, 0)); None or (0, 0) is the
            paper's unconstrained argmax.
        trace: run the encoder, TPP and both heads as TorchScript traces (`rev_core.traced`):
            the same numbers bit for bit, about half the step time on the development CPU.
        batched_guard: sample the guard's unsteered plan and the plan through TPP's unguarded
            slots in one GDH batch (see `_plan_through_new_slots`); False samples them one after
            the other. Both plan the same (up to float rounding of a batch of two); the batch
            makes the reaction to a new point faster.
    """

    def __init__(self, model, cfg, normalizer, device='cpu', ddim_steps=None, tpp_every=None,
                 interpolator=INTERPOLATOR_LDH, seed=0, num_threads=1, retarget_m=POINT_RETARGET_M,
                 noise_scale=1.0, gripper_guard=CHECKPOINT_GUARD, trace=True, batched_guard=True) -> None:
        if interpolator != INTERPOLATOR_LDH and interpolator not in INTERPOLATORS:
            raise ValueError(f'interpolator must be ldh or one of {sorted(INTERPOLATORS)}')
        if tpp_every is not None and tpp_every < 1:
            raise ValueError('tpp_every must be >= 1 or None')
        if num_threads is not None:
            torch.set_num_threads(num_threads)
        self.model, self.cfg, self.norm = model.to(device).eval(), cfg, normalizer
        self.trace = trace
        self.device, self.interpolator, self.tpp_every = torch.device(device), interpolator, tpp_every
        self.ddim_steps = ddim_steps or cfg.diffusion.ddim_steps
        self.n1, self.n2 = cfg.trajectory.n1, cfg.trajectory.n2
        self.generator = torch.Generator().manual_seed(seed)
        self.tpp_calls = 0
        self.guard_resamples = 0  # batched_guard: new slots the guard moved (the plan sampled again)
        self.batched_guard = bool(batched_guard)
        self.retarget_m = float(retarget_m)
        if not 0.0 <= float(noise_scale) <= 1.0:
            raise ValueError(f'noise_scale must be in 0..1, got {noise_scale}')
        self.noise_scale = float(noise_scale)
        self.gripper_guard = gripper_guard
        self.points: list[np.ndarray] = []   # referring points in order, m
        self._given: list[np.ndarray] = []   # the points as last given (a reached one moves on here)
        self.ks: list[int | None] = []       # their slots (None = not assigned)
        self._history: list[np.ndarray] = []
        self._restart, self._tpp_pending, self._steps = False, False, 0
        self.abort = None       # () -> bool, polled before every network call: True gives the step up
        # (anchors (N1, 8) wire quaternions, ks) -> None, as soon as the GDH is done
        self.on_anchors: Callable[[np.ndarray, list[int | None]], None] | None = None

    @classmethod
    def from_checkpoint(cls, ckpt_dir, device='cpu', ddim_steps=None, tpp_every=None,
                        interpolator=INTERPOLATOR_LDH, seed=0, num_threads=1, noise_scale=1.0,
                        gripper_guard=CHECKPOINT_GUARD, trace=True, batched_guard=True) -> 'RevPolicy':
        """Load the EMA weights of a checkpoint directory (CheckpointError if unusable)."""
        model, cfg, normalizer = load_model(ckpt_dir, ema=True)
        return cls(model, cfg, normalizer, device, ddim_steps, tpp_every, interpolator, seed, num_threads,
                   noise_scale=noise_scale, gripper_guard=gripper_guard, trace=trace,
                   batched_guard=batched_guard)

    def warm_up(self, obs: Observation | None = None) -> float:
        """Trace the networks now (steps with and without a new referring point on `obs`, by
        default a black image at the origin pose for an 'rgb' checkpoint), so no real step pays
        for it; the policy's state and sampler noise are as before. Returns the seconds it took.
        Does nothing without `trace` or, for non-rgb encoders, without `obs`."""
        if not self.trace or (obs is None and self.cfg.encoder.type != 'rgb'):
            return 0.0
        start = time.perf_counter()
        if obs is None:
            size = self.cfg.encoder.image_size
            obs = Observation(np.zeros((size, size, 3), dtype=np.uint8),
                              np.array([0.25, 0.0, 0.25, 0.0, 1.0, 0.0, 0.0]), 0.0)
        saved, noise = self._snapshot(), self.generator.get_state()
        try:
            # twice, as a trace is optimised on its second run; each time a step through a new point
            # (TPP, the guard's GDH batch of two) and a plain one (the GDH batch of one)
            for _ in range(2):
                self.reset(obs.tcp_pose, obs.gripper)
                self.set_referring_points([np.asarray(obs.tcp_pose[:3], dtype=float) + [0.0, 0.0, 0.05]])
                self.step(obs)
                self.step(obs)
        finally:
            self._restore(saved)
            self.generator.set_state(noise)
        return time.perf_counter() - start

    _STATE = ('_history', 'points', '_given', 'ks', '_restart', '_tpp_pending', '_steps', 'tpp_calls',
              'guard_resamples')

    def _snapshot(self) -> dict:
        """The episode state (history, points, slots, flags), copied, for `_restore`."""
        return {name: list(v) if isinstance(v := getattr(self, name), list) else v for name in self._STATE}

    def _restore(self, saved: dict) -> None:
        for name, value in saved.items():
            setattr(self, name, value)

    # ----------------------------------------------------------------- state
    @property
    def done(self) -> bool:
        """True once the last anchor N1 - 1 has been reached."""
        return self.i >= self.n1 - 1

    def _current(self) -> int | None:
        """Index of the first point not yet reached, else the last point, None without points."""
        if not self.points:
            return None
        return next((j for j in range(len(self.points)) if not self.reached(j)), len(self.points) - 1)

    @property
    def point(self) -> np.ndarray | None:
        """(3,) the first referring point not yet reached (the last one once all are)."""
        j = self._current()
        return None if j is None else self.points[j]

    @property
    def k(self) -> int | None:
        """Slot of `point` (None without a point or before TPP ran)."""
        j = self._current()
        return None if j is None else self.ks[j]

    def reset(self, tcp_pose7, gripper) -> None:
        """Start an episode: history = [current pose]; keeps a referring point (TPP re-runs)."""
        self._history = [self._action(tcp_pose7, gripper)]
        self._restart, self._steps = False, 0
        self.ks = [None] * len(self.points)
        self._tpp_pending = bool(self.points)

    def set_referring_point(self, p3) -> None:
        """Set, move or clear (None) a single referring point, m in base_link (see below)."""
        self.set_referring_points(None if p3 is None else [p3])

    def set_referring_points(self, points, new: bool | None = None) -> str:
        """Replace the referring points (M, 3) in order, m in base_link; None or [] clears.

        `new` overrides the distance rule when the caller tracked the points itself (policy_node
        compares every message with the one before; the points reach here only once per
        re-plan): False keeps a list of the same length as the same list, True makes it new.

        Returns what happened: 'cleared', 'retargeted' (the same list moved by at most
        `retarget_m` per point since the last call: slots and history kept, the constraints
        follow the points; a reached point stays where it was hit, but its later moves are
        still measured from where it was last given, so a tracked point that drifts on after
        it was passed restarts nothing),
        or 'new' (history restarts from the pose observed at the next step, TPP re-runs).
        """
        pts = [] if points is None else [np.asarray(p, dtype=np.float64).reshape(3) for p in points]
        given, self._given = self._given, pts
        if not pts:
            self.points, self.ks, self._tpp_pending = [], [], False
            return 'cleared'
        same_length = len(pts) == len(self.points) == len(given)
        if same_length and (not new if new is not None else all(
                np.linalg.norm(p - q) <= self.retarget_m for p, q in zip(pts, given))):
            self.points = [q if self.reached(j) else p for j, (p, q) in enumerate(zip(pts, self.points))]
            return 'retargeted'
        self.points, self.ks = pts, [None] * len(pts)
        self._restart, self._tpp_pending = True, True
        return 'new'

    # ------------------------------------------------------------------ step
    def step(self, obs: Observation) -> Segment:
        """Plan and return the next segment (a hold segment once `done`)."""
        t_start = time.perf_counter()
        saved = self._snapshot()
        if self._restart or not self._history:
            self._history, self._restart, self._steps = [self._action(obs.tcp_pose, obs.gripper)], False, 0
        if self.done:
            return self._hold_segment()
        timings: dict[str, float] = {}
        try:
            with torch.inference_mode():
                feat = self._timed(timings, 'encode_ms', self._encode, obs)
                if self._tpp_due():
                    anchors = self._plan_through_new_slots(feat, timings)
                else:
                    anchors = self._timed(timings, 'gdh_ms', self._predict_anchors, feat)
                if self.on_anchors is not None:
                    self.on_anchors(self._wire(anchors), list(self.ks))
                fine = self._timed(timings, 'interp_ms', self._interpolate, anchors, feat)
        except PlanAborted:  # as if the step had not been asked for
            self._restore(saved)
            raise
        self._history.append(anchors[self.i + 1].copy())
        self._steps += 1
        timings['total_ms'] = (time.perf_counter() - t_start) * 1e3
        return Segment(A.to_wire_quat_pose(fine[:, A.POSE]), fine[:, A.GRIPPER].copy(), self.i - 1,
                       self._wire(anchors), self.k, timings, self._points_array(), list(self.ks))

    def _points_array(self) -> np.ndarray:
        return np.array(self.points).reshape(-1, 3)

    @staticmethod
    def _timed(timings, key, fn, *args):
        t = time.perf_counter()
        out = fn(*args)
        timings[key] = (time.perf_counter() - t) * 1e3
        return out

    def _hold_segment(self) -> Segment:
        last = self._history[-1]
        fine = np.repeat(last[None], self.n2, axis=0)
        return Segment(A.to_wire_quat_pose(fine[:, A.POSE]), fine[:, A.GRIPPER].copy(), self.i,
                       self._wire(self._padded_history()), self.k, {'total_ms': 0.0},
                       self._points_array(), list(self.ks))
