"""Plausibility gate for measured joint states: reject what the arm cannot physically have done.

A measured state (6,) rad is accepted when it is finite, inside the joint limits (plus a small
tolerance) and reachable from the last accepted state at the URDF joint speeds::

    |q - q_ref| <= max_velocity * min(t - t_ref, max_gap_s) + jump_tolerance_rad   (every joint)

The time allowance is capped at `max_gap_s`: a receiver starved of the CPU for a while (or a
stream that paused) does not open the gate wide for whatever arrives next. A real arm that did
move that far in the gap is taken once it is confirmed, as below.

A state that breaks only the last rule is a candidate discontinuity (a simulator reset, a
teleport, a driver restart). It becomes the new reference only once `confirm_count` states in a
row, spread over at least `confirm_s`, agree with each other; a single bogus message (or a stream
of them interleaved with the real one) is rejected and never resynced to. The first reference
is confirmed the same way.

Example::

    gate = JointStateGate(lower, upper, robot.ARM_MAX_VELOCITY)
    verdict = gate.check(q, now_s)      # verdict.accepted, verdict.jumped, verdict.reason
"""
from dataclasses import dataclass

import numpy as np

MAX_ABS_RAD = 1e3  # anything larger is not an angle: reported without printing 1e300 values


@dataclass
class GateVerdict:
    """What the gate did with a measured state.

    Args:
        accepted: True when q became the reference (use it).
        jumped: True when it was accepted as a confirmed discontinuity (or the first reference).
        reason: why it was rejected or why it jumped, in words ('' when accepted normally).
    """

    accepted: bool
    jumped: bool = False
    reason: str = ''


class JointStateGate:
    """Accepts measured joint states that a real arm could have produced (see module docstring).

    Args:
        lower: (6,) joint lower limits, rad.
        upper: (6,) joint upper limits, rad.
        max_velocity: (6,) fastest physically possible joint speeds, rad/s (the URDF limits).
        limit_tolerance_rad: how far outside the limits a measurement may read (encoder noise).
        jump_tolerance_rad: allowance on top of the speed bound (noise, clock jitter).
        confirm_count: consecutive agreeing states that confirm a discontinuity.
        confirm_s: shortest time span those states must cover, s.
        max_gap_s: longest time allowance of the speed bound, s (see the module docstring).
    """

    def __init__(self, lower, upper, max_velocity, limit_tolerance_rad: float = 0.05,
                 jump_tolerance_rad: float = 0.05, confirm_count: int = 5, confirm_s: float = 0.02,
                 max_gap_s: float = 0.1):
        self.lower = np.asarray(lower, float) - limit_tolerance_rad
        self.upper = np.asarray(upper, float) + limit_tolerance_rad
        self.max_velocity = np.asarray(max_velocity, float)
        self.jump_tolerance = float(jump_tolerance_rad)
        self.confirm_count = int(confirm_count)
        self.confirm_s = float(confirm_s)
        self.max_gap_s = float(max_gap_s)
        self.reset()

    def reset(self) -> None:
        """Forget the reference: the next states must confirm a new one."""
        self.q_ref = None
        self.t_ref = None
        self._candidate = []  # [(t, q)] agreeing states that jumped away from the reference

    def _plausible(self, q, t, q_from, t_from) -> bool:
        reach = self.max_velocity * min(max(t - t_from, 0.0), self.max_gap_s) + self.jump_tolerance
        return bool(np.all(np.abs(q - q_from) <= reach))

    def check(self, q, now_s: float) -> GateVerdict:
        """Judge one measured state.

        Args:
            q: (6,) measured joint positions, rad.
            now_s: receive time, s (monotonic within one gate).

        Returns:
            GateVerdict.
        """
        q = np.asarray(q, float).ravel()
        problem = self._range_problem(q)
        if problem:
            return GateVerdict(False, reason=problem)
        if self.q_ref is not None and self._plausible(q, now_s, self.q_ref, self.t_ref):
            self.q_ref, self.t_ref, self._candidate = q, now_s, []
            return GateVerdict(True)
        return self._confirm(q, now_s)

    def _range_problem(self, q) -> str:
        if q.size != self.lower.size:
            return f'{q.size} joint positions, expected {self.lower.size}'
        if not np.all(np.isfinite(q)):
            return 'joint positions are NaN or inf'
        if np.any(np.abs(q) > MAX_ABS_RAD):
            return f'joint positions up to {np.max(np.abs(q)):.3g} rad are not angles'
        outside = np.flatnonzero((q < self.lower) | (q > self.upper))
        if outside.size:
            return 'outside the joint limits: ' + ', '.join(
                f'joint{i + 1} {q[i]:.3f} rad' for i in outside)
        return ''

    def _confirm(self, q, now_s: float) -> GateVerdict:
        """Collect agreeing jumped states; accept once confirmed, else reject."""
        last = self._candidate[-1] if self._candidate else None
        if last is not None and self._plausible(q, now_s, last[1], last[0]):
            self._candidate.append((now_s, q))
        else:
            self._candidate = [(now_s, q)]
        span = now_s - self._candidate[0][0]
        if len(self._candidate) >= self.confirm_count and span >= self.confirm_s:
            first = self.q_ref is None
            jump = 0.0 if first else float(np.max(np.abs(q - self.q_ref)))
            self.q_ref, self.t_ref, self._candidate = q, now_s, []
            reason = ('first joint states confirmed' if first else
                      f'joints jumped by up to {jump:.3f} rad and stayed there (reset or restart)')
            return GateVerdict(True, jumped=True, reason=reason)
        if self.q_ref is None:
            return GateVerdict(False, reason='waiting for consistent joint states')
        jump = float(np.max(np.abs(q - self.q_ref)))
        return GateVerdict(False, reason=f'jump of {jump:.3f} rad in {now_s - self.t_ref:.3f} s '
                                         f'is faster than the joints can move')
