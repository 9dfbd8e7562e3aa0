"""SegmentFeeder: planned segments into policy_node's target queue, with no gap and no jump.

It hands the planner its next request (at most one in flight: the episode's reset, a re-plan
for new points, or the next step once the queue is down to the lookahead), collects the answer
and queues it (TargetStream.push), or splices a re-plan in after the queued target it was planned
from (TargetStream.splice: continuous in position and velocity). It also keeps the target player
told: which targets went out (the points passed), a hold pose before an episode's first plan,
whether a plan is coming, whether to stream. No ROS: the node passes in the planner, the player,
its inputs and callables, and calls `tick` from its feed thread and the player's reports.
"""
import time
from collections import deque

import numpy as np

from rev_ros.rollout.point_follow import follow_weights
from rev_ros.rollout.point_passes import PointPasses
from rev_ros.rollout.reach_hold import reach_index

LOOKAHEAD_MARGIN = 1.5  # adaptive lookahead: the slowest recent step times this, plus 2 targets
RESUME_MOVED_M = 0.01  # a tcp that moved more than this during a planning hold is planned from again


class SegmentFeeder:
    """Requests plans, queues and splices them, and drives the player.

    Args:
        planner: a PlannerProcess or PlannerThread (submit, poll, busy, done).
        stream: the TargetStream (its sink tells the player every change of the queue).
        inbox: the point list in force and the one waiting (`points`, `pending_points`, `take`,
            `drop_pending`: a PointInbox).
        inputs: the measured state (`tcp_pose`, `gripper_m`, `observation(start_s, target)`: a
            LiveInputs).
        cfg: callable returning the node's PolicyNodeConfig (read at each use).
        active: callable, True while an episode runs.
        may_plan: callable, True when a plan may be asked for between the node's timer ticks.
        show: show(segment) makes a collected plan the one shown (anchors, markers, status).
        anchors_out_at: callable, when the anchors of the plan in flight went out (monotonic s) or None.
        log: log(text) at info level; warn: warn(text, key) on the node's status.
        lock: the lock the node's timer holds too.
        player: the target player (send, check, last_seq, dry_ticks); may be set after construction.
        clock: monotonic time, s.
    """

    def __init__(self, planner, stream, inbox, inputs, cfg, active, may_plan, show, anchors_out_at, log, warn,
                 lock, player=None, clock=time.monotonic):
        self.planner, self.stream, self.inbox, self.inputs, self.cfg = planner, stream, inbox, inputs, cfg
        self.active, self.may_plan, self.show, self.anchors_out_at = active, may_plan, show, anchors_out_at
        self.log, self.warn, self.lock, self.player, self.clock = log, warn, lock, player, clock
        self.passes = PointPasses()   # which points the stream has passed (their anchors streamed)
        self.stream_open = False      # set by the node's timer: running, nothing holds the arm
        self._player_open = False     # what the player was last told
        self._player_hold = False     # the player was given a hold pose
        self._player_expecting = False
        self._dry_seen = 0
        self._asked_generation = 0    # passes.generation when the request in flight was submitted
        self._reset_wanted = False    # a reset request waits for the planner
        self._streaming = False       # a target went out since the episode (re)started
        self._held_first = None       # (result, follow, generation): the episode's first plan, see queue_plan
        self._planned_from = None     # where the episode's first plan started (xyz)
        self._splice_timing = (None, None)  # (points arrived, re-plan submitted) of the last re-plan, monotonic s
        self.last_replan = -float('inf')
        self.last_step_ms = 0.0
        self.last_replan_ms = 0.0     # new points -> their plan collected, the last time
        self.step_seconds = deque(maxlen=10)    # planning times of the last steps (adaptive lookahead)
        self.splice_seconds = deque(maxlen=10)  # and of the last re-plans for new points

    # ---- the episode --------------------------------------------------------------------
    def restart(self, count: int) -> None:
        """A new episode from the measured pose with `count` points: the queue and the plan in
        flight are dropped, a reset request waits for the planner."""
        self.planner.invalidate()
        self.stream.clear()
        self._held_first = None
        self.passes.new_list(count)
        self._reset_wanted, self._streaming = True, False

    def new_list(self, count: int) -> None:
        """A new point list of `count` points: nothing passed, queued targets follow no point."""
        self.passes.new_list(count)
        self.stream.stop_following()

    def finished(self) -> bool:
        """Nothing queued, nothing to plan, no list waiting: the last anchor is reached."""
        return (not len(self.stream) and self.planner.done and not self.planner.busy
                and self.inbox.pending_points is None)

    def moved_since_planned(self) -> bool:
        """The measured tcp is more than RESUME_MOVED_M from where the episode's first plan started."""
        start, tcp = self._planned_from, self.inputs.tcp_pose
        return start is None or tcp is None or float(np.linalg.norm(tcp[:3] - start)) > RESUME_MOVED_M

    # ---- the player ---------------------------------------------------------------------
    def attach(self, player) -> None:
        """`player` plays the queue from now on: it is told every change of it."""
        self.player = player
        self.stream.sink = player.send

    def send_follow(self, cfg) -> None:
        """Tell the player how to follow moving points and how long a referring anchor waits for the arm."""
        self.player.send(('follow', cfg.follow_moving_points, cfg.point_lead_s, cfg.follow_max_offset_m))
        self.player.send(('reach', cfg.reach_tolerance_m, cfg.reach_max_hold_s))

    def set_open(self, is_open: bool) -> None:
        """Tell the player whether to stream (only a change)."""
        if is_open != self._player_open:
            self._player_open = is_open
            self.player.send(('open', is_open))

    def check_dry(self) -> None:
        """Warn when the player ran dry since the last call."""
        if self.player.dry_ticks != self._dry_seen:
            self._dry_seen = self.player.dry_ticks
            self.warn(f'target stream ran dry waiting for a planning step (last {self.last_step_ms:.0f} ms, '
                      f'budget {self.cfg().step_budget_ms:.0f} ms)', key='budget')

    def tick(self) -> None:
        """Feed thread, at the control rate (and after each report of a stream process): learn
        which targets the player streamed (the points passed), give it a hold pose at the measured
        tcp before an episode's first plan, tell it whether a plan is coming, then keep the queue
        fed (feed)."""
        with self.lock:
            streamed = self.stream.sync(self.player.last_seq)
            for seq in streamed:
                self.passes.streamed(seq)
            self._streaming = self._streaming or bool(streamed)
            tcp = self.inputs.tcp_pose
            waiting = (self.active() and (self.planner.busy or self._held_first is not None)
                       and not self._streaming and not self.stream.queue
                       and tcp is not None)  # nothing queued yet this episode
            if waiting or self._player_hold:
                self._player_hold = waiting
                self.player.send(('hold', tcp.copy() if waiting else None, self.inputs.gripper_m))
            self.player.check(self._player_open and bool(self.stream.queue))
            if self.planner.busy != self._player_expecting:
                self._player_expecting = self.planner.busy
                self.player.send(('expecting', self.planner.busy))
        self.feed()

    def feed(self) -> None:
        """Collect a finished plan and ask for the next step once the queue is down to the
        lookahead, without waiting for the node's executor (behind a flood of joint states it
        is late, and the queue ran dry meanwhile)."""
        with self.lock:
            if self.stream_open and self.active() and len(self.stream) <= self.lookahead():
                self.replan_now(collect=True)

    # ---- planning -----------------------------------------------------------------------
    def replan_now(self, collect: bool = False) -> None:
        """Collect a finished plan and submit the next request between timer ticks, when
        `may_plan` (the timer does the rest)."""
        if not self.may_plan():
            return
        if collect:
            self.collect()
        self.submit()

    def submit(self) -> None:
        """Hand the planner its next request (at most one in flight): reset, splice or step."""
        if self.planner.busy:
            return
        now = self.clock()
        inbox = self.inbox
        self._asked_generation = self.passes.generation  # its anchors count only for this list
        if self._reset_wanted:
            self._reset_wanted = False
            self._planned_from = self.inputs.tcp_pose[:3].copy()
            self.planner.submit(self.observation(), 'reset', points=inbox.points)
            inbox.drop_pending()  # planned through by this reset
        elif inbox.pending_points is not None and now - self.last_replan >= self.cfg().min_replan_interval_s:
            if self._held_first is not None:  # the episode's first plan: queue it now, splice into it
                held, self._held_first = self._held_first, None
                self.queue_plan(*held)
            target = self.stream.splice_point(self.splice_ahead())
            obs = self.observation(target)
            points, new, arrived = inbox.take()
            self.planner.submit(obs, 'splice', points=points, seq=None if target is None else target.seq, new=new,
                                t=arrived)
            self._splice_timing = (arrived, now)
            self.last_replan = now
        elif len(self.stream) <= self.lookahead() and not self.planner.done:
            self.planner.submit(self.observation())

    def observation(self, target=None):
        """The measured observation (at `target`: that queued target's pose). Its time_s is when
        its chunk starts: after the queue (or the queue up to `target`) has streamed."""
        held = len(self._held_first[0].chunk) if self._held_first is not None else 0
        queued = len(self.stream) + held if target is None else next(
            (n + 1 for n, t in enumerate(self.stream.queue) if t.seq == target.seq), 0)
        return self.inputs.observation(self.clock() + queued / self.cfg().control_rate_hz, target)

    def targets_during(self, seconds: float) -> int:
        """Targets streamed in `seconds` at the control rate, rounded up."""
        return int(np.ceil(max(seconds, 0.0) * self.cfg().control_rate_hz))

    def lookahead(self) -> int:
        """Queued targets at which the next segment is planned (see adaptive_lookahead)."""
        cfg = self.cfg()
        if not cfg.adaptive_lookahead:
            return cfg.lookahead
        # before any step was timed, assume one takes the budget: the node's first steps ran
        # the stream dry (133 ms, once a stale stop) at a load of 3-5 with the fixed lookahead
        slowest = max(self.step_seconds, default=cfg.step_budget_ms / 1000.0)
        return max(cfg.lookahead, self.targets_during(LOOKAHEAD_MARGIN * slowest) + 2)

    def splice_ahead(self) -> int:
        """How many queued targets ahead a re-plan for new points starts (its plan should be
        ready before the arm gets there)."""
        recent = max(self.splice_seconds, default=0.0) if self.cfg().adaptive_lookahead else 0.0
        seconds = max(recent, self.last_step_ms / 1000.0, 0.001) * (1.25 if recent else 1.0)
        return self.targets_during(seconds) + 1

    def collect(self) -> None:
        """Take a finished plan from the planner, if any, and queue or splice it."""
        try:
            result = self.planner.poll()
        except Exception as err:  # a planning failure is reported, the node keeps running
            self.warn(f'planning failed: {err!r}', key='planning')
            return
        if result is None:
            return
        req = result.request
        if req.kind == 'splice' and result.segment is not None:
            self._log_replan(result)
        if result.segment is not None:
            self.last_step_ms = 1000.0 * result.seconds
            (self.splice_seconds if req.kind == 'splice' else self.step_seconds).append(result.seconds)
        follow = self.follow_weights(result)
        held, self._held_first = self._held_first, None
        if req.kind == 'reset' or (req.kind == 'splice' and (req.seq is None or self.stream.last is None)):
            self.stream.clear()
            self.passes.forget_all()
            if req.kind == 'reset' and result.chunk and not self.planner.done:
                self._held_first = (result, follow, self._asked_generation)
                self.show(result.segment)
                return
            self.queue_plan(result, follow, self._asked_generation)
        elif req.kind == 'splice':
            if result.chunk:
                self.passes.forget_after(req.seq)
            self.stream.splice(req.seq, result.chunk, follow, reach_index(result.segment, len(result.chunk)))
            self.queue_plan(result, None, self._asked_generation, pushed=True)
        else:
            if held is not None:
                self.queue_plan(*held)
            self.queue_plan(result, follow, self._asked_generation)

    def _log_replan(self, result) -> None:
        """How long a re-plan for new points took, by stage."""
        arrived, submitted = self._splice_timing
        if arrived is None:
            return
        self.last_replan_ms = 1000.0 * (self.clock() - arrived)
        timings = getattr(result.segment, 'timings', None) or {}
        stages = ', '.join(f'{k[:-3]} {v:.0f}' for k, v in timings.items() if k != 'total_ms')
        out_at = self.anchors_out_at()
        anchors_out = f'anchors out {1000 * (out_at - arrived):.0f} ms, ' if out_at and out_at > arrived else ''
        self.log(f're-plan for new points: waited {1000 * (submitted - arrived):.0f} ms for the planner, '
                 f'planned in {1000 * result.seconds:.0f} ms ({stages} ms), {anchors_out}collected '
                 f'{1000 * (self.clock() - arrived):.0f} ms after the points arrived')

    def queue_plan(self, result, follow, generation, pushed: bool = False) -> None:
        """Queue a plan's chunk (unless `pushed`: spliced already) and watch its anchors.

        An episode's first plan (a reset) is held back until the next step is planned too
        (collect): queued alone it gave the stream one segment (8 targets, 0.27 s) to ride
        out the next planning step, which ran it dry at the start of episodes on the loaded
        machine (133 ms, once a stale stop); meanwhile the hold pose is streamed."""
        if not pushed:
            self.stream.push(result.chunk, follow, reach_index(result.segment, len(result.chunk)))
        segment = result.segment
        if segment is not None:
            self.passes.watch(segment, result.chunk, self.stream.queue, generation)
        self.show(segment)

    def follow_weights(self, result):
        """The follow entries of each target of a plan (rev_ros.rollout.point_follow), or None."""
        if not self.cfg().follow_moving_points or result.segment is None or not result.chunk:
            return None
        return follow_weights(result.segment, [pose for pose, _ in result.chunk])
