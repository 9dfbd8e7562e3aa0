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
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from rev_core import actions as A
from rev_core.checkpoint import load_model
from rev_core.diffusion import ddim_sample, initial_noise
from rev_core.frame_fit import fit_images
from rev_core.interpolation import INTERPOLATORS
from rev_core.local_head import from_residual, to_residual
from rev_core.masks import gdh_mask, gdh_referring_mask, ldh_mask
from rev_core.pointcloud import CloudSettings, DepthFrame, cloud_from_frame
from rev_core.traced import TracedCall

POINT_RETARGET_M = 0.05  # moves up to this re-target the same slots; larger ones are new points
INTERPOLATOR_LDH = 'ldh'
CHECKPOINT_GUARD = 'checkpoint'  # RevPolicy(gripper_guard=...): the checkpoint's slot_transformer.gripper_guard


class PlanAborted(Exception):
    """A step given up because `RevPolicy.abort` said so (the policy's state is as before it)."""


def guarded_slots(gripper, before: int, after: int) -> np.ndarray:
    """The `before` slots ahead of each gripper change and the `after` slots from it on.

    A change is at slot t when gripper[t] != gripper[t - 1] (t is the first anchor with the new
    command); slots t - before .. t + after - 1 are guarded. (0, 0) guards nothing.

    Args:
        gripper: (N1,) binary gripper command per anchor (1 = closed).
        before, after: guard widths, anchors (>= 0).

    Returns:
        (N1,) bool.
    """
    out = np.zeros(np.size(gripper), dtype=bool)
    for t in A.gripper_change_indices(gripper):
        out[max(t - before, 0): t + after] = True
    return out


@dataclass
class Observation:
    """What the policy sees at one anchor step.

    Args:
        image: (H, W, 3) uint8 RGB of any size (fitted to the model input by rev_core.frame_fit).
        tcp_pose: (7,) measured pose x y z qx qy qz qw, m.
        gripper: gripper state in 0..1 (1 = closed; thresholded at 0.5).
        depth: the depth image with its intrinsics and base_T_camera (a
            `rev_core.pointcloud.DepthFrame`), aligned with `image`; required by
            `encoder.type: points` checkpoints, ignored by 'rgb' ones.
        state: (state_dim,) privileged simulator state (object pose, goal), required by the
            DIAGNOSTIC `encoder.type: state` checkpoints only (simulation, never a live robot).
    """

    image: np.ndarray
    tcp_pose: np.ndarray
    gripper: float
    depth: DepthFrame | None = None
    state: np.ndarray | None = None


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
                 noise_scale=1.0, gripper_guard=CHECKPOINT_GUARD, trace=True, batched_guard=True):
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
        self.on_anchors = None  # (anchors (N1, 8) wire quaternions, ks) -> None, as soon as the GDH is done

    @classmethod
    def from_checkpoint(cls, ckpt_dir, device='cpu', ddim_steps=None, tpp_every=None,
                        interpolator=INTERPOLATOR_LDH, seed=0, num_threads=1, noise_scale=1.0,
                        gripper_guard=CHECKPOINT_GUARD, trace=True, batched_guard=True) -> 'RevPolicy':
        """Load the EMA weights of a checkpoint directory (CheckpointError if unusable)."""
        model, cfg, normalizer = load_model(ckpt_dir, ema=True)
        return cls(model, cfg, normalizer, device, ddim_steps, tpp_every, interpolator, seed, num_threads,
                   noise_scale=noise_scale, gripper_guard=gripper_guard, trace=trace,
                   batched_guard=batched_guard)

    @property
    def trace(self) -> bool:
        """True when the networks run as traces (`rev_core.traced.TracedCall`)."""
        return self._trace

    @trace.setter
    def trace(self, value: bool) -> None:
        self._trace = bool(value)
        self._net = {}

    def _run(self, name: str, *args):
        """Call the model's network `name` (encoder, tpp, gdh, ldh), traced when `trace` is on; a
        network replaced on the model gets a fresh trace. Raises PlanAborted when `abort` says so."""
        if self.abort is not None and self.abort():
            raise PlanAborted('step given up')
        module, call = getattr(self.model, name), self._net.get(name)
        if call is None or call.module is not module:
            call = self._net[name] = TracedCall(module, self._trace)
        return call(*args)

    @property
    def gripper_guard(self) -> tuple[int, int] | None:
        """(before, after) slots TPP leaves free around a gripper change, None when off."""
        return self._gripper_guard

    @gripper_guard.setter
    def gripper_guard(self, value) -> None:
        if isinstance(value, str) and value == CHECKPOINT_GUARD:
            value = self.cfg.slot_transformer.gripper_guard
        guard = None if value is None or not any(value) else tuple(int(v) for v in value)
        if guard is not None and (len(guard) != 2 or min(guard) < 0):
            raise ValueError(f'gripper_guard must be (before, after) anchors >= 0, got {value}')
        self._gripper_guard = guard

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

    def reached(self, j: int) -> bool:
        """True once point j's anchor is in the history (its segment has been commanded)."""
        return self.ks[j] is not None and bool(self._history) and self.ks[j] <= self.i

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

    def _action(self, tcp_pose, gripper) -> np.ndarray:
        a = A.make_action(np.asarray(tcp_pose, dtype=np.float64), np.asarray(gripper))
        a[A.ROT] = A.to_hemisphere(a[A.ROT], self.norm.quat_reference)
        return a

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
        timings = {}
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

    def _tpp_due(self) -> bool:
        if not self.points or self.i >= self.n1 - 1:
            return False
        if self.tpp_every is not None and self._steps % self.tpp_every == 0:
            self.ks = [None] * len(self.points)  # the ablation re-predicts every slot, reached or not
            return True
        return self._tpp_pending and bool(self._pending_points())

    def _proprio(self, obs: Observation) -> np.ndarray:
        """(8,) the pose + gripper the encoder sees: the measured ones, or for a checkpoint trained
        on commanded labels its own last commanded anchor (what its training proprioception was)."""
        if self.cfg.labels == 'commanded':
            return self._history[-1]
        return self._action(obs.tcp_pose, obs.gripper)

    def _encode(self, obs: Observation) -> torch.Tensor:
        proprio = self._tensor(self.norm.normalize(self._proprio(obs)))[None]
        return self._run('encoder', self._encoder_input(obs), proprio)  # (1, F)

    def _encoder_input(self, obs: Observation) -> torch.Tensor:
        """(1, 3, S, S) uint8 image, (1, M, 3|6) cloud or (1, state_dim) state, as the
        checkpoint's encoder.type needs."""
        enc = self.cfg.encoder
        if enc.type == 'points':
            if obs.depth is None:
                raise ValueError('this checkpoint observes point clouds: the Observation needs depth')
            return self._tensor(cloud_from_frame(obs.depth, CloudSettings.from_encoder(enc), obs.image))[None]
        if enc.type == 'state':
            if obs.state is None or np.shape(obs.state) != (enc.state_dim,):
                raise ValueError(f'this DIAGNOSTIC checkpoint observes the simulator state: the Observation '
                                 f'needs state ({enc.state_dim},); it runs in simulation only')
            return self._tensor(obs.state)[None]
        return fit_images(np.asarray(obs.image)[None], enc.image_size).to(self.device)

    def _tensor(self, x) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)

    def _padded_history(self) -> np.ndarray:
        known = np.zeros((self.n1, A.ACTION_DIM))
        known[: self.i + 1] = self.history
        return known

    def _pending_points(self) -> list[int]:
        """Indices of the points whose anchor is not in the history yet, in order."""
        return [j for j in range(len(self.points)) if not self.reached(j)]

    def _plan_through_new_slots(self, feat, timings: dict) -> np.ndarray:
        """TPP for every pending point in order (i < k_1 < k_2 < ... <= N1 - 1, None if no
        room), then the global plan through them: (N1, 8) physical anchors. Sets timings'
        tpp_ms (the TPP network and the slot choice) and gdh_ms (every GDH sample).

        With `gripper_guard` the slots need an unsteered plan first. With `batched_guard` that
        plan and the plan through TPP's unguarded slots are sampled in one batch of two: when
        the guard moves no slot the second one is the plan (one GDH pass where the sequential
        order needs two, so the reaction to a new point is faster: docs/BENCHMARKS.md); when it
        moves one, the plan is sampled again through the guarded slots from the noise drawn for it. Each sample
        starts from the noise the sequential order gives it, so both orders plan the same.
        """
        t0 = time.perf_counter()
        pending, logits = self._slot_logits(feat)
        ks = self._choose_slots(pending, logits, np.zeros(self.n1, dtype=bool))
        plan, noise, gdh_ms = None, None, 0.0
        if self.gripper_guard is not None and pending:
            t = time.perf_counter()
            if self.batched_guard:
                self._assign_slots(pending, ks)
                noise = [self._initial_noise(), self._initial_noise()]  # the sequential order's draws
                unsteered = self._padded_history(), gdh_mask(self.i, self.n1)
                guide, plan = self._sample_batch(feat, [unsteered, self._gdh_known()], noise)
                guarded = self._guard(guide)
            else:
                guarded = self._guarded_slots(feat)
            gdh_ms = (time.perf_counter() - t) * 1e3
            guarded_ks = self._choose_slots(pending, logits, guarded)
            if guarded_ks != ks:  # the guard moved a slot: the batch's plan went through the old one
                ks, plan = guarded_ks, None
                if self.batched_guard:
                    self.guard_resamples += 1
        self._assign_slots(pending, ks)
        self.tpp_calls += 1
        self._tpp_pending = False
        timings['tpp_ms'] = (time.perf_counter() - t0) * 1e3 - gdh_ms
        if plan is None:
            t = time.perf_counter()
            plan = self._sample_batch(feat, [self._gdh_known()], None if noise is None else noise[1:])[0]
            gdh_ms += (time.perf_counter() - t) * 1e3
        timings['gdh_ms'] = gdh_ms
        return plan

    def _slot_logits(self, feat) -> tuple[list[int], list[torch.Tensor]]:
        """The pending points that get a slot (the last ones wait unassigned, k = None, when
        there are more than free slots) and TPP's (N1,) slot logits of each."""
        hist = self._tensor(self.norm.normalize(self._padded_history()))[None]
        split = torch.tensor([self.i], device=self.device)
        pending = self._pending_points()
        for j in pending[self.n1 - 1 - self.i:]:
            self.ks[j] = None
        pending = pending[:self.n1 - 1 - self.i]
        logits = [self._run('tpp', hist, split, self._tensor(self.norm.normalize_point(self.points[j]))[None],
                            feat)[0] for j in pending]
        return pending, logits

    def _choose_slots(self, pending: list[int], logits: list[torch.Tensor], guarded: np.ndarray) -> list[int]:
        """k_j = the best slot after k_{j-1} (and after i) that keeps room for the later points
        and is not `guarded` (N1,) bool, unless every such slot is guarded."""
        lowest, ks = self.i + 1, []
        slots = torch.arange(self.n1, device=self.device)
        blocked_by_guard = torch.as_tensor(guarded, device=self.device)
        for n, scores in enumerate(logits):
            highest = self.n1 - 1 - (len(pending) - 1 - n)  # keep a slot for each later point
            outside = (slots < lowest) | (slots > highest)
            blocked = outside | blocked_by_guard
            scores = scores.clone()
            scores[blocked if not bool(blocked.all()) else outside] = float('-inf')
            ks.append(int(scores.argmax()))
            lowest = ks[-1] + 1
        return ks

    def _assign_slots(self, pending: list[int], ks: list[int]) -> None:
        for j, k in zip(pending, ks):
            self.ks[j] = k

    def _guarded_slots(self, feat) -> np.ndarray:
        """(N1,) bool: the slots `gripper_guard` keeps free, around the gripper changes of the
        history followed by an unsteered global plan (one extra GDH sample)."""
        if self.gripper_guard is None:
            return np.zeros(self.n1, dtype=bool)
        return self._guard(self._sample_anchors(feat, self._padded_history(), gdh_mask(self.i, self.n1)))

    def _guard(self, unsteered: np.ndarray) -> np.ndarray:
        """(N1,) bool: the slots `gripper_guard` keeps free around the gripper changes of the
        unsteered plan (N1, 8) (its history and what the GDH plans after it)."""
        return guarded_slots(unsteered[:, A.GRIPPER], *self.gripper_guard)

    def _gdh_known(self) -> tuple[np.ndarray, np.ndarray]:
        known, mask = self._padded_history(), gdh_mask(self.i, self.n1)
        for j in self._pending_points():
            k = self.ks[j]
            if k is not None and k > self.i:
                known[k, A.TRANS] = self.points[j]
                mask = np.maximum(mask, gdh_referring_mask(self.i, k, self.n1))
        return known, mask

    def _predict_anchors(self, feat) -> np.ndarray:
        return self._sample_anchors(feat, *self._gdh_known())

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

    def _hold_segment(self) -> Segment:
        last = self._history[-1]
        fine = np.repeat(last[None], self.n2, axis=0)
        return Segment(A.to_wire_quat_pose(fine[:, A.POSE]), fine[:, A.GRIPPER].copy(), self.i,
                       self._wire(self._padded_history()), self.k, {'total_ms': 0.0},
                       self._points_array(), list(self.ks))
