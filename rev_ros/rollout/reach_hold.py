r"""Holding a referring anchor until the arm has reached it (beyond the paper).

The segment that ends at a referring anchor is time-scaled and its anchor held for
`referring_dwell` targets (rev_ros.rollout.time_scaling), but the arm may still be behind it:
through the nodes the executed tcp came 2-5 cm behind the anchor when it was streamed, 15 cm
after a re-plan that put the point at the very next anchor, and then cut the corner (a miss
of 3.6 cm, `rev bench referring`). So the last target of that dwell is streamed again, tick
after tick, while the measured tcp is farther than `tolerance_m` from it, for at most
`max_hold_s`: the stream waits for the arm at the point, not after it::

    targets    ... n6  n7  [A]  A  A  A  A+ A+ A+ ...  m1 m2 ...   (A anchor, A+ held again)
    tcp                         \________ within tolerance_m of A: go on _/

A hold never moves a target, it only repeats one, so the command stays within every limit;
a point the arm cannot reach costs `max_hold_s` once. One object for both paths: the
in-process rollout (rev_ros.rollout.inprocess) and policy_node's StreamPlayer use it.
"""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ReachHold:
    """Args:
        tolerance_m: the hold ends once the measured tcp is this close to the held target, m.
        max_hold_s: the hold ends after this long whatever the tcp (0: never hold), s.
    """

    tolerance_m: float = 0.005
    max_hold_s: float = 0.6

    def keeps(self, target_xyz, tcp_xyz, held_s: float) -> bool:
        """True while the target (3,) m should be streamed again: the tcp (3,) m (None: not
        known) is still farther than tolerance_m from it and it was held less than max_hold_s."""
        if tcp_xyz is None or held_s >= self.max_hold_s:
            return False
        gap = float(np.linalg.norm(np.asarray(tcp_xyz, dtype=float)[:3] - np.asarray(target_xyz, dtype=float)[:3]))
        return bool(np.isfinite(gap)) and gap > self.tolerance_m


def reach_index(segment, count: int) -> int | None:
    """Index of the target of a chunk (`count` targets, its dwell included) that holds for the
    arm: its last one when the segment ends at a referring anchor (k = i + 1), else None.

    Args:
        segment: the rev_core Segment the chunk was made from (i, ks).
        count: targets in the chunk.
    """
    ks = [k for k in (getattr(segment, 'ks', None) or []) if k is not None]
    if count <= 0 or segment is None or segment.i + 1 not in ks:
        return None
    return count - 1
