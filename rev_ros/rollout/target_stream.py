"""TargetStream: the queue of tcp targets a node streams, and splicing a new plan into it.

Every target gets a sequence number. A re-plan for a new referring point is planned from the
pose of a target still ahead in the queue (`splice_point`), while the queue keeps streaming;
when the plan is ready it is spliced in after that target::

    queue      ... t41 t42 [t43] t44 t45 t46          (t43 = splice target, s = 43)
    new plan              [p0 ] n1  n2  n3 ... n8     (p0 = pose of t43, n8 = anchor 1)
    streamed   ... t41 t42  t43  b1  b2  b3 ... b8    b_m = (1 - w_m) o_m + w_m n_m

The old continuation o (t44, t45, ..., then its last pose held) is blended into the new plan
with the smoothstep w_m = 3u^2 - 2u^3, u = m / L, over the new plan's first segment (L
targets, up to and including its end anchor), so position and velocity are continuous at the
splice and the anchor itself is exact (w = 1 there). When the plan comes late (t43 already
streamed) the new plan's targets for the instants already past are skipped and the blend
starts from the stream as it is now; but at least MIN_BLEND targets are left to blend into
the anchor (`splice_skip`): a plan later than that runs behind its time by the rest.

A `sink` (rev_ros.rollout.stream_player.StreamPlayer.apply, or the pipe to the process that
plays the stream) gets every change of the queue as a command; the owner then learns what was
streamed from the player (`sync`) instead of popping the targets itself.
"""
from collections import deque
from dataclasses import dataclass

import numpy as np

MIN_BLEND = 6  # targets (0.2 s at 30 Hz) a late splice keeps to blend into the new plan's anchor


@dataclass
class Target:
    """One streamed target: pose (7,) x y z qx qy qz qw (m), gripper opening (m), sequence number,
    the moving points it follows when it is streamed ((j, w, anchor_xyz) entries,
    rev_ros.rollout.point_follow; () for none), and whether it is streamed again until the arm
    has reached it (`reach`: a referring anchor's last target, rev_ros.rollout.reach_hold)."""

    pose: np.ndarray
    opening_m: float
    seq: int
    follow: tuple = ()
    reach: bool = False


def smoothstep(u: float) -> float:
    """3u^2 - 2u^3 for u in [0, 1]: 0 and 1 at the ends, flat at both (the blend weights here and
    in rev_ros.rollout.point_follow)."""
    return u * u * (3.0 - 2.0 * u)


def _blend(old: np.ndarray, new: np.ndarray, w: float) -> np.ndarray:
    q_new = new[3:] if np.dot(old[3:], new[3:]) >= 0 else -new[3:]
    q = (1 - w) * old[3:] + w * q_new
    q = q / np.linalg.norm(q)
    return np.concatenate([(1 - w) * old[:3] + w * new[:3], q if q[3] >= 0 else -q])


def _anchor_index(chunk: list) -> int:
    """Index of the chunk's end anchor: its first target at the chunk's last pose (a dwell
    repeats it)."""
    return next(m for m, (p, *_) in enumerate(chunk) if np.array_equal(p, chunk[-1][0]))


def splice_skip(chunk: list, late: int) -> int:
    """How many of `chunk`'s first targets a splice skips when their instants were streamed
    `late` (>= 0) ticks ago: all of them, but never so many that fewer than MIN_BLEND targets
    are left to blend into the end anchor. A plan later than that is played that much behind
    its time instead: blended over a few targets, a plan that diverged from the stream by
    6-8 cm made 3 cm steps between two targets (CI, a late splice under load).

    Args:
        chunk: [(pose7, opening_m, ...), ...] or [Target-like (pose, ...)], its end anchor last.
        late: instants of the chunk already streamed.
    """
    if not chunk:
        return 0
    return int(min(max(late, 0), max(0, _anchor_index(chunk) + 1 - MIN_BLEND)))


def _index_after_skip(m, skipped: int, count: int) -> int | None:
    """Where target m (None: none) of a `count`-target chunk is once its first `skipped` are
    dropped (a chunk skipped whole keeps its last target); None if it was dropped."""
    if m is None:
        return None
    if skipped >= count:
        return 0 if m == count - 1 else None
    return m - skipped if m >= skipped else None


def blend_splice(start: np.ndarray, old: list, chunk: list) -> list:
    """`chunk` [(pose7, opening_m), ...] (its m-th target for the m-th instant after the splice
    target) blended into the old continuation `old` [pose7, ...] (the same instants; its last
    pose, else `start`, held beyond it) with the smoothstep over the chunk's first segment (up
    to and including its end anchor, where the weight is 1: the anchor is exact)."""
    length = _anchor_index(chunk) + 1
    blended = []
    for m, (pose, opening) in enumerate(chunk):
        o = old[m] if m < len(old) else (old[-1] if old else start)
        w = 1.0 if m >= length - 1 else smoothstep((m + 1) / length)
        blended.append((_blend(o, np.asarray(pose, dtype=float), w) if w < 1.0 else pose, opening))
    return blended


class TargetStream:
    """Targets waiting to be streamed, the last one streamed, and splicing."""

    def __init__(self, sink=None):
        self.queue = deque()
        self.last = None          # the Target streamed last
        self._next_seq = 0
        self.sink = sink          # called with each change of the queue (a StreamPlayer command)

    def _send(self, command) -> None:
        if self.sink is not None:
            self.sink(command)

    def __len__(self) -> int:
        return len(self.queue)

    def clear(self) -> None:
        """Drop every queued target (the stream stops until new ones are pushed)."""
        self.queue.clear()
        self._send(('clear',))

    def push(self, chunk, follow=None, reach=None) -> None:
        """Append [(pose7, opening_m), ...] (`follow`: the follow entries of each, or None;
        `reach`: the index of the target that holds for the arm, or None)."""
        targets = self._targets(chunk, follow, reach)
        self.queue.extend(targets)
        self._send(('append', targets))

    def _targets(self, chunk, follow, reach=None) -> list:
        """Targets with the next sequence numbers (target `reach` of them holds for the arm)."""
        targets = []
        for m, (pose, opening) in enumerate(chunk):
            entries = follow[m] if follow is not None and m < len(follow) else ()
            targets.append(Target(np.asarray(pose, dtype=float), float(opening), self._next_seq, entries, m == reach))
            self._next_seq += 1
        return targets

    def stop_following(self) -> None:
        """Queued targets follow no point any more (their list was replaced)."""
        for target in self.queue:
            target.follow = ()
        self._send(('unfollow',))

    def sync(self, last_seq: int) -> list:
        """The player streamed up to target `last_seq`: drop the queued targets up to it (those
        it skipped in a late splice too) and return their sequence numbers."""
        done = []
        while self.queue and self.queue[0].seq <= last_seq:
            self.last = self.queue.popleft()
            done.append(self.last.seq)
        return done

    def splice_point(self, ahead: int) -> Target | None:
        """The queued target `ahead` places ahead (clipped to the queue), else the last streamed."""
        if self.queue:
            return self.queue[min(max(int(ahead), 0), len(self.queue) - 1)]
        return self.last

    def splice(self, seq: int, chunk, follow=None, reach=None) -> int:
        """Continue after target `seq` with `chunk` (planned from that target's pose; `follow`:
        the follow entries of each of its targets, or None; `reach`: the index in `chunk` of
        the target that holds for the arm, or None).

        Returns:
            How many targets of `chunk` were skipped because their time had already passed.
        """
        if not chunk:
            return 0
        kept = [t for t in self.queue if t.seq <= seq]
        old = [t.pose for t in self.queue if t.seq > seq]
        late = 0 if kept or self.last is None else max(0, self.last.seq - seq)
        streamed_since = splice_skip(chunk, late)
        if follow is not None:
            follow = list(follow)[streamed_since:] if len(chunk) > streamed_since else list(follow)[-1:]
        reach = _index_after_skip(reach, streamed_since, len(chunk))
        chunk = list(chunk)[streamed_since:] or [chunk[-1]]
        start = kept[-1].pose if kept else (self.last.pose if self.last is not None else chunk[0][0])
        self.queue = deque(kept)
        raw = self._targets(chunk, follow, reach)
        for target, (pose, _) in zip(raw, blend_splice(start, old, chunk)):
            self.queue.append(Target(np.asarray(pose, dtype=float), target.opening_m, target.seq, target.follow,
                                     target.reach))
        # the player blends the raw plan into what it has queued itself (it may be further on)
        self._send(('splice', seq, streamed_since, raw))
        return streamed_since
