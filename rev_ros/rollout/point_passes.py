"""PointPasses: which referring points the target stream has taken the arm through.

Point j of the list is passed once the target that is its anchor (the end target of the segment
whose end slot is the point's k) has been streamed. Anchors count only for the list they were
planned for: every new list (and every restarted episode) starts a new generation, and a plan
asked for under an older generation marks nothing. Without that, an old point's anchor target
still queued when a new point replaced it marked the new point passed as soon as it was
streamed (`rev bench referring` found the first point after each reset "passed" 0.3 s after it
was published, before the arm had been sent anywhere near it).
"""
import numpy as np


class PointPasses:
    """The passed flags of the current point list and the queued targets that will set them."""

    def __init__(self):
        self.passed = []        # per point of the list: its anchor target has been streamed
        self.generation = 0     # counts the lists (and episode restarts) so far
        self._at = {}           # queued target seq -> index of the point whose anchor it is

    def new_list(self, count: int) -> None:
        """A new list of `count` points (or the same list in a restarted episode): nothing
        passed, and the anchors of plans asked for before now count no more."""
        self.passed = [False] * int(count)
        self._at = {}
        self.generation += 1

    @property
    def all_passed(self) -> bool:
        return all(self.passed)

    def watch(self, segment, chunk, queue, generation: int) -> None:
        """After `chunk` (the targets [(pose7, opening_m), ...] of `segment`) was queued: a point
        whose anchor ends the segment is passed when that target is streamed (at once when the
        target is no longer queued). `generation`: the one the plan was asked for under."""
        if generation != self.generation or not chunk:
            return
        for j, k in enumerate(getattr(segment, 'ks', [])):
            if k != segment.i + 1 or j >= len(self.passed):
                continue
            anchor = next((t.seq for t in queue if np.array_equal(t.pose, chunk[-1][0])), None)
            if anchor is None:
                self.passed[j] = True
            else:
                self._at[anchor] = j

    def forget_after(self, seq: int) -> None:
        """Targets after `seq` were replaced (a splice): their anchors no longer count."""
        self._at = {s: j for s, j in self._at.items() if s <= seq}

    def forget_all(self) -> None:
        """Every queued target was replaced."""
        self._at = {}

    def streamed(self, seq: int) -> None:
        """Target `seq` went out."""
        j = self._at.pop(seq, None)
        if j is not None and j < len(self.passed):
            self.passed[j] = True
