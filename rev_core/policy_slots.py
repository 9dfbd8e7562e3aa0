"""The slot planning side of RevPolicy: TPP's slots for the referring points, the gripper guard.

`SlotPlanning` runs TPP for the pending points in order, chooses their slots (keeping room for
the later points, away from the slots `gripper_guard` keeps free around the gripper changes of
an unsteered plan) and builds the GDH inpainting problem through them (see `rev_core.policy`).
"""
from __future__ import annotations

import time

import numpy as np
import torch

from rev_core import actions as A
from rev_core.masks import gdh_mask, gdh_referring_mask
from rev_core.policy_heads import HeadSampling

CHECKPOINT_GUARD = 'checkpoint'  # RevPolicy(gripper_guard=...): the checkpoint's slot_transformer.gripper_guard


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


class SlotPlanning(HeadSampling):
    """TPP and the slot choice of RevPolicy, and the GDH plan through the chosen slots."""

    tpp_every: int | None
    tpp_calls: int
    guard_resamples: int
    batched_guard: bool
    _steps: int
    _tpp_pending: bool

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

    def reached(self, j: int) -> bool:
        """True once point j's anchor is in the history (its segment has been commanded)."""
        k = self.ks[j]
        return k is not None and bool(self._history) and k <= self.i

    def _tpp_due(self) -> bool:
        if not self.points or self.i >= self.n1 - 1:
            return False
        if self.tpp_every is not None and self._steps % self.tpp_every == 0:
            self.ks = [None] * len(self.points)  # the ablation re-predicts every slot, reached or not
            return True
        return self._tpp_pending and bool(self._pending_points())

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
        return guarded_slots(unsteered[:, A.GRIPPER], *(self.gripper_guard or (0, 0)))  # None guards nothing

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
