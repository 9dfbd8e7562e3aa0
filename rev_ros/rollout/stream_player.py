"""StreamPlayer: plays out the targets a TargetStream queued, one per control tick.

policy_node keeps the plan (its TargetStream: queue, splices, blending, sequence numbers) and
hands every change of the queue to a player as a command; the player publishes one target per
tick, wherever it runs. In its own process (rev_ros.nodes.stream_process, the default) the
tick never waits for the interpreter lock of the node, whose executor thread may be
descheduled while holding it: with the stream thread in the node's process, under SCHED_FIFO
even, single publishes took up to 39 ms on the loaded 2-core machine (`rev bench referring`).

Commands (tuples, picklable; `apply`):

    ('append', [Target, ...])                 queue these after the others
    ('splice', seq, first_m, [Target, ...])   a new plan (not blended) after target `seq`: its
                                              target m (counted from first_m) is for the m-th
                                              instant after `seq`; those whose instant has
                                              already been streamed are skipped (never the last,
                                              nor so many that fewer than MIN_BLEND are left),
                                              and the rest is blended into what is queued here
                                              (TargetStream.splice's blend, from the stream as
                                              it is now: continuous however late the plan is)
    ('clear',)                                drop every queued target
    ('unfollow',)                             queued targets follow no point any more
    ('open', bool)                            stream (True) or publish nothing (False)
    ('hold', pose7 | None, opening_m)         while nothing is queued, stream this pose (the
                                              measured tcp before an episode's first plan);
                                              cleared by the next append or splice
    ('expecting', bool)                       a plan is coming: an empty tick counts as dry
    ('track', t, points | None)               a moving point was seen (None: forget the track)
    ('follow', enabled, lead_s, max_offset_m) how the targets follow a moving point
    ('tcp', xyz, t)                           the measured tcp position (3,), m, at monotonic t, s
                                              (CLOCK_MONOTONIC is the machine's: any process)
    ('reach', tolerance_m, max_hold_s)        how a referring anchor's last target waits for the
                                              arm (rev_ros.rollout.reach_hold): it is streamed
                                              again while the tcp (known within TCP_FRESH_S) is
                                              farther than tolerance_m, for at most max_hold_s;
                                              a splice or a clear ends the wait
"""
from collections import deque

import numpy as np

from rev_ros.rollout.point_follow import PointTrack, follow_offset, shifted
from rev_ros.rollout.reach_hold import ReachHold
from rev_ros.rollout.target_stream import Target, blend_splice, splice_skip

HISTORY = 512  # sequence numbers of the targets streamed last (late splices count them)
TCP_FRESH_S = 0.25  # a tcp older than this is not known: no target waits for it


class StreamPlayer:
    """The queue a stream ticks through (not thread-safe: the owner locks)."""

    def __init__(self):
        self.queue = deque()
        self.history = deque(maxlen=HISTORY)
        self.last_seq = -1        # sequence number of the target streamed last (-1: none)
        self.last_pose = None     # its planned pose (7,)
        self.streamed = 0         # targets streamed so far (the hold pose included)
        self.dry_ticks = 0        # open ticks with nothing to stream while a plan was coming
        self.open = False
        self.expecting = False
        self.hold = None          # (pose7, opening_m) or None
        self.track = PointTrack()
        self.follow = (True, 0.1, 0.08)
        self.reach = ReachHold()
        self.tcp = None           # (monotonic s it was measured, (3,) m) or None
        self.held = None          # (Target, monotonic s it was first streamed): waiting for the arm
        self.held_ticks = 0       # ticks that streamed a target again for the arm

    def apply(self, command) -> None:
        """Carry out one command (module docstring)."""
        kind, args = command[0], command[1:]
        if kind == 'append':
            self.queue.extend(args[0])
            self.hold = None
        elif kind == 'splice':
            self._splice(*args)
            self.hold, self.held = None, None
        elif kind == 'clear':
            self.queue.clear()
            self.held = None
        elif kind == 'unfollow':
            for target in self.queue:
                target.follow = ()
        elif kind == 'open':
            self.open = bool(args[0])
        elif kind == 'hold':
            self.hold = None if args[0] is None else (args[0], float(args[1]))
        elif kind == 'expecting':
            self.expecting = bool(args[0])
        elif kind == 'track':
            if args[1] is None:
                self.track.clear()
            else:
                self.track.add(args[0], args[1])
        elif kind == 'follow':
            self.follow = (bool(args[0]), float(args[1]), float(args[2]))
        elif kind == 'tcp':
            self.tcp = (float(args[1]), np.asarray(args[0], dtype=float)[:3].copy())
        elif kind == 'reach':
            self.reach = ReachHold(float(args[0]), float(args[1]))
        else:
            raise ValueError(f'unknown stream command {kind!r}')

    def _splice(self, seq: int, first_m: int, targets) -> None:
        kept = deque(t for t in self.queue if t.seq <= seq)
        old = [t.pose for t in self.queue if t.seq > seq]
        late = 0 if kept else sum(1 for s in self.history if s > seq)
        targets = list(targets)
        skip = splice_skip([(t.pose,) for t in targets], late - int(first_m))
        targets = targets[skip:] or targets[-1:]
        start = kept[-1].pose if kept else (self.last_pose if self.last_pose is not None else targets[0].pose)
        blended = blend_splice(start, old, [(t.pose, t.opening_m) for t in targets])
        self.queue = kept
        self.queue.extend(Target(np.asarray(pose, dtype=float), t.opening_m, t.seq, t.follow, t.reach)
                          for t, (pose, _) in zip(targets, blended))

    def next(self, now: float):
        """The (pose7, opening_m) to publish at monotonic time `now`, or None (closed, or
        nothing queued and no hold)."""
        if not self.open:
            return None
        again = self._held_again(now)
        if again is not None:
            return again
        if self.queue:
            target = self.queue.popleft()
            self.last_seq, self.last_pose = target.seq, target.pose
            self.history.append(target.seq)
            self.streamed += 1
            self.held = (target, now) if target.reach else None
            return self._pose(target, now), target.opening_m
        if self.hold is not None:
            self.streamed += 1
            return self.hold
        self.dry_ticks += int(self.expecting)
        return None

    def _held_again(self, now: float):
        """The held target once more (pose7, opening_m) while the arm has not reached it, else
        None (and the hold is over). Held ticks are not instants of the plan: a late splice
        does not count them (the history keeps each sequence number once)."""
        if self.held is None:
            return None
        target, since = self.held
        tcp = self.tcp[1] if self.tcp is not None and now - self.tcp[0] <= TCP_FRESH_S else None
        pose = self._pose(target, now)
        if not self.reach.keeps(pose[:3], tcp, now - since):
            self.held = None
            return None
        self.streamed += 1
        self.held_ticks += 1
        return pose, target.opening_m

    def _pose(self, target, now: float):
        enabled, lead_s, max_offset_m = self.follow
        if not target.follow or not enabled:
            return target.pose
        return shifted(target.pose, follow_offset(target.follow, self.track, now, lead_s, max_offset_m))
