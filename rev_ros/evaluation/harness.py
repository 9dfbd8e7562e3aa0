"""Evaluation harness behind `rev eval`: RePR, SuR, SmS per task, setting and method.

Settings come from the registry of `sim_bridge.referring_points` (plain, via, ood_0.1..0.4,
detour, under_table, out_of_reach, and whatever is registered there); the scene facts they
need (IK reachability, the expert's executed path) from `rev_ros.evaluation.settings`.

Methods (all through the same PolicyController and ArmServo, built by rev_core.methods.load_method):
    rev                   ReV (LDH), TPP once per point
    linear, cubic, min_snap   the LDH replaced by interpolation
    rev_tpp1/2/4          TPP re-run every 1, 2, 4 anchor steps
    none                  the ReV checkpoint with the point withheld (RePR floor; one roll-out per
                          seed scores every setting, see EpisodeRunner.run_group)
    guided                a DP without point conditioning, steered by guidance (dp checkpoint;
                          ReV's GDH with the point withheld when no dp checkpoint is given)
    dp_concat             the DP baseline, point concatenated (needs a dp checkpoint)

Episodes run in worker processes (`workers`); each episode reseeds the policy's sampler with
the scene seed and rebuilds the servo, so outcomes do not depend on the number of workers or
on which worker ran which episode. An episode that raises is scored as a failure of kind
'error' (with the message) instead of ending the run, and every finished roll-out is appended
to a journal (`rev_ros.evaluation.journal`) as it comes, so a crash or Ctrl-C keeps what was
done and `rev eval --resume` runs only the rest.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from sim_bridge.referring_points import setting_names

SETTINGS = setting_names()
METHODS = {
    'rev': dict(method='rev'),
    'linear': dict(method='linear'),
    'cubic': dict(method='cubic'),
    'min_snap': dict(method='min_snap'),
    'rev_tpp1': dict(method='rev', tpp_every=1),
    'rev_tpp2': dict(method='rev', tpp_every=2),
    'rev_tpp4': dict(method='rev', tpp_every=4),
    'rev_unguarded': dict(method='rev', gripper_guard=(0, 0)),  # the paper's TPP argmax (no gripper guard)
    'rev_no_lead': dict(method='rev', controller=dict(lead_moving_points=False)),  # moving points aimed where seen
    'rev_no_follow': dict(method='rev', controller=dict(follow_moving_points=False)),  # planned targets streamed as planned
    'none': dict(method='none'),
    'guided': dict(method='guided'),
    'dp_concat': dict(method='dp_concat'),
}
POINT_BLIND = ('none',)  # never see the points: one roll-out per seed scores every setting (run_group)
DP_METHODS = ('dp_concat',)  # need a dp_concat checkpoint; 'guided' prefers one
BASELINE_SETTINGS = ('via', 'detour')
EPSILON_M = 0.05
Z95 = 1.959963984540054
FAILURES = ('grasp_missed', 'dropped', 'placed_outside_target', 'time_out', 'point_missed', 'other', 'error')
LIFTED_M = 0.02   # object raised this much above its start counts as lifted
CLOSED_BELOW_M = 0.04  # commanded opening below this is 'closed'
GRASP_WINDOW_S = 1.0  # the grasp offset is the closest tcp approach this long after closing


@dataclass
class EpisodeOutcome:
    """One evaluated roll-out.

    Args:
        task: task name.
        setting: one of SETTINGS.
        method: one of METHODS.
        seed: scene seed.
        task_success: the task's own success check at the end.
        min_distance_m: closest tcp approach to the referring point(s) (the largest over several
            points; None for 'plain').
        tcp_path: (T, 3) executed tcp positions at the control rate.
        dt: control period, s.
        failure: None for a success (task and point), else one of FAILURES.
        grasp_offset_m: tcp-object distance when the gripper first closed (None if it never did).
        points: (M, 3) referring points of the episode.
        rep: repeat index: the sampler noise of repeat r > 0 is seeded with (seed, r) instead
            of seed (`rev eval --repeats`, for the trajectory figure).
        slots: TPP slot k of each point at the end of the episode (ReV's heads; [] otherwise).
        gripper_changes: anchors of the executed history where the gripper command changed
            (ReV's heads; [] otherwise): with `slots`, where a point was visited relative to
            the grasp and the release.
        wall_s: seconds the roll-out took (shared by the settings of one POINT_BLIND roll-out).
        error: the exception of an episode that raised (failure 'error'), else None.
    """

    task: str
    setting: str
    method: str
    seed: int
    task_success: bool
    min_distance_m: float | None
    tcp_path: np.ndarray
    dt: float
    failure: str | None = None
    grasp_offset_m: float | None = None
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    rep: int = 0
    slots: list = field(default_factory=list)
    gripper_changes: list = field(default_factory=list)
    wall_s: float = 0.0
    error: str | None = None


def slot_record(policy) -> tuple[list, list]:
    """(slots, gripper_changes) of a ReV-headed policy after its episode; ([], []) for others."""
    from rev_core import actions as A
    inner = getattr(policy, 'policy', policy)  # WithheldPointPolicy wraps one
    if not hasattr(inner, 'ks') or not getattr(inner, '_history', None):
        return [], []
    changes = A.gripper_change_indices(np.asarray(inner.history)[:, A.GRIPPER])
    return [None if k is None else int(k) for k in inner.ks], [int(c) for c in changes]


# ------------------------------------------------------------------------------ failures
@dataclass
class EpisodeTrace:
    """What the failure classification looks at (all at the control rate unless noted).

    Args:
        kind: task kind ('pick_place', 'lift', 'push').
        tcp: (T, 3) tcp positions, m.
        target_opening: (S,) commanded gripper openings per control step, m.
        object_start: (3,) object centre at the start, m.
        object_path: (C, 3) object centre at every chunk boundary and at the end, m.
        object_end: (3,) object centre at the end, m.
        finished: the policy emitted its last segment within the step limit.
        task_success: the task's own rule.
        point_ok: every referring point reached (True without points).
        dt: control period of tcp and target_opening, s.
    """

    kind: str
    tcp: np.ndarray
    target_opening: np.ndarray
    object_start: np.ndarray
    object_path: np.ndarray
    object_end: np.ndarray
    finished: bool
    task_success: bool
    point_ok: bool
    dt: float = 1.0 / 30.0


def grasp_offset(trace: EpisodeTrace, window_s: float = GRASP_WINDOW_S) -> float | None:
    """tcp-object distance (m) where the fingers came together, None when it never closes.

    The gripper is commanded closed while the arm is still descending (the measured tcp lags
    the command and the fingers take about 0.8 s to close), so the offset is the tcp's closest
    approach to the object's start centre within `window_s` after the first closing command. A
    centred grasp reads about 1.5 cm (the expert grasps 1.5 cm above the cube's centre).
    """
    closed = np.flatnonzero(np.asarray(trace.target_opening) < CLOSED_BELOW_M)
    if trace.kind == 'push' or not len(closed):
        return None
    first = min(int(closed[0]), len(trace.tcp) - 1)
    last = min(first + int(round(window_s / trace.dt)) + 1, len(trace.tcp))
    return float(np.linalg.norm(trace.tcp[first:last] - trace.object_start, axis=1).min())


def classify_failure(trace: EpisodeTrace) -> str | None:
    """None for a success, else the first failure that explains it (FAILURES order).

    grasp_missed: the object was never lifted (push: never moved 1 cm); dropped: lifted, then
    back near its start height while the gripper was still commanded closed (lift: not held
    at the end); placed_outside_target: released or pushed but not in the target;
    time_out: the policy had not finished within the step limit; point_missed: the task
    succeeded but a referring point was not reached.
    """
    if trace.task_success and trace.point_ok:
        return None
    if trace.task_success:
        return 'point_missed'
    if not trace.finished:
        return 'time_out'
    z0, path = trace.object_start[2], np.vstack([trace.object_path, trace.object_end[None]])
    if trace.kind == 'push':
        moved = np.linalg.norm(path[:, :2] - trace.object_start[:2], axis=1).max()
        return 'grasp_missed' if moved < 0.01 else 'placed_outside_target'
    lifted = path[:, 2] > z0 + LIFTED_M
    if not lifted.any():
        return 'grasp_missed'
    if trace.kind == 'lift':
        return 'dropped'
    still_closed = float(np.asarray(trace.target_opening)[-1]) < CLOSED_BELOW_M
    fell = trace.object_end[2] < z0 + 0.5 * LIFTED_M
    return 'dropped' if fell and still_closed else 'placed_outside_target'


# ------------------------------------------------------------------------------ grid
def default_grid(dp_available: bool = True):
    """(method, setting) pairs of the full evaluation: ReV on every setting; the baselines
    (interpolators, none, guided, dp_concat when a dp checkpoint exists) on via and detour;
    the TPP-frequency ablation on via."""
    grid = [('rev', s) for s in SETTINGS]
    for m in ('linear', 'cubic', 'min_snap', 'none', 'guided') + (DP_METHODS if dp_available else ()):
        grid += [(m, s) for s in BASELINE_SETTINGS]
    grid += [(m, 'via') for m in ('rev_tpp1', 'rev_tpp2', 'rev_tpp4')]
    return grid


def referring_point_for(setting: str, task, tcp, object_position, seed: int):
    """The first referring point (3,) of `setting` for a scene without IK/expert facts, or None.

    Kept for callers that only have positions; settings that need reachability or the
    expert's path (ood_*, detour) must go through rev_ros.evaluation.settings.SceneSettings.
    """
    from sim_bridge.referring_points import SceneFacts, make_setting
    pose = np.concatenate([np.asarray(tcp, dtype=float)[:3], [0, 0, 0, 1]])
    return make_setting(setting, SceneFacts(task, seed, pose, np.asarray(object_position, dtype=float))).point


# ------------------------------------------------------------------------------ workers
@dataclass
class EvalSpec:
    """Everything a worker needs to run episodes.

    Args:
        task: task name.
        checkpoint: ReV checkpoint directory.
        dp_checkpoint: dp_concat checkpoint directory or None.
        guidance_scale: guidance step size of `guided`.
        cache_dir: expert path cache root (None: no disk cache).
        ddim_steps: DDIM steps of every method's sampler (None: each checkpoint's own).
    """

    task: str
    checkpoint: str
    dp_checkpoint: str | None = None
    guidance_scale: float = 0.5
    cache_dir: str | None = 'out/cache/expert_paths'
    ddim_steps: int | None = None


class EpisodeRunner:
    """One world, IK and policy cache; runs (method, setting, seed) jobs independently."""

    def __init__(self, spec: EvalSpec):
        import torch

        from rev_ros.arm.kinematics import PiperKinematics
        from rev_ros.evaluation.settings import SceneSettings
        from sim_bridge.tasks import load_task
        from sim_bridge.world import SimWorld
        torch.set_num_threads(1)
        self.spec = spec
        self.task = load_task(spec.task)
        self.world = SimWorld(self.task)
        self.kin = PiperKinematics()
        self.settings = SceneSettings(self.task, spec.cache_dir)
        self.policies = {}

    def close(self):
        self.world.close()

    def checkpoint_for(self, method: str) -> str:
        """The checkpoint a method runs on (guided: the dp one when given)."""
        if method in DP_METHODS or (METHODS[method]['method'] == 'guided' and self.spec.dp_checkpoint):
            if not self.spec.dp_checkpoint:
                raise ValueError(f'method {method} needs --dp-checkpoint (a `rev train --method dp_concat` run)')
            return self.spec.dp_checkpoint
        return self.spec.checkpoint

    def policy(self, method: str):
        if method not in self.policies:
            from rev_core.methods import load_method
            kw = dict(METHODS[method])
            name = kw.pop('method')
            kw.pop('controller', None)
            if name == 'guided':
                kw['guidance_scale'] = self.spec.guidance_scale
            if self.spec.ddim_steps:
                kw['ddim_steps'] = self.spec.ddim_steps
            self.policies[method] = load_method(self.checkpoint_for(method), name, **kw)
        return self.policies[method]

    def run(self, job) -> EpisodeOutcome:
        """job = (method, setting, seed[, rep]) -> EpisodeOutcome."""
        method, setting, seed = job[:3]
        return self.run_group((method, (setting,), seed) + tuple(job[3:]))[0]

    def run_group(self, job) -> list:
        """job = (method, settings, seed[, rep]) -> [EpisodeOutcome per setting].

        A method in POINT_BLIND never sees the points, so its roll-out is the same for every
        setting of the seed: it runs once and is scored against each setting's points (the
        closest approach to a static point at every physics step, as for one setting alone).
        Other methods run once per setting.
        """
        method, settings, seed = job[:3]
        rep = int(job[3]) if len(job) > 3 else 0
        t0 = time.perf_counter()
        try:
            outcomes = self._run_group(method, settings, seed, rep)
        except Exception as err:  # one broken episode is scored, not fatal to the run
            self.policies.pop(method, None)  # rebuilt from the checkpoint for the next episode
            return [self._errored(method, s, seed, rep, err) for s in settings]
        for o in outcomes:
            o.wall_s = (time.perf_counter() - t0) / (1 if method in POINT_BLIND else len(settings))
        return outcomes

    def _errored(self, method, setting, seed, rep, err) -> EpisodeOutcome:
        """The outcome of an episode that raised `err`: a failure of kind 'error'."""
        try:
            points = np.asarray(self.settings.setting(setting, self.world, seed).points, dtype=float).reshape(-1, 3)
        except Exception:
            points = np.zeros((0, 3))
        return EpisodeOutcome(self.task.name, setting, method, int(seed), False, None, np.zeros((0, 3), np.float32),
                              float(self.task.dt), 'error', None, points, rep,
                              error=f'{type(err).__name__}: {err}'[:500])

    def _run_group(self, method, settings, seed, rep) -> list:
        if method not in POINT_BLIND or len(settings) == 1:
            return [self._run_one(method, s, seed, rep) for s in settings]
        specs = [self.settings.setting(s, self.world, seed) for s in settings]
        statics = [_static_point(spec) for spec in specs]
        extra = [p for p in statics if p is not None]
        result, controller, start_obj, objects = self._roll_out(method, seed, rep, [], None, None, extra)
        outcomes, j = [], 0
        for setting, spec, static in zip(settings, specs, statics):
            points = np.asarray(spec.points, dtype=float).reshape(-1, 3)
            dist = None
            if static is not None:
                dist, j = result.extra_min_distances[j], j + 1
            outcomes.append(self._scored(method, setting, seed, rep, result, controller, points, start_obj,
                                         objects, spec.motion, dist))
        return outcomes

    def _run_one(self, method, setting, seed, rep) -> EpisodeOutcome:
        spec = self.settings.setting(setting, self.world, seed)
        points = np.asarray(spec.points, dtype=float).reshape(-1, 3)
        result, controller, start_obj, objects = self._roll_out(method, seed, rep, points, spec.motion,
                                                                _static_point(spec))
        return self._scored(method, setting, seed, rep, result, controller, points, start_obj, objects,
                            spec.motion)

    def _roll_out(self, method, seed, rep, points, motion, static_point, extra_points=()):
        """One episode of `method` on seed (world reset there): (RolloutResult, controller,
        object centre at the start, object centres before every chunk)."""
        from rev_ros.arm.servo import ArmServo, ServoConfig
        from rev_ros.rollout.inprocess import run_episode
        from rev_ros.rollout.policy_controller import ControllerConfig, PolicyController
        policy = self.policy(method)
        _reseed(policy, seed if rep == 0 else seed * 1000 + rep)
        controller = PolicyController(policy, ControllerConfig(**METHODS[method].get('controller', {})))
        controller.set_referring_points(list(points))  # [] clears what a cached policy kept from its last episode
        if motion is not None:
            controller = MovingPoints(controller, motion)
        servo = ArmServo(ServoConfig(rate_hz=self.world.sim.physics_hz), self.kin)
        objects = []  # object centre before every chunk (the first one: at the start)

        def on_chunk(chunk, obs):
            objects.append(self.world.object_position())
        result = run_episode(self.world, controller, servo, seed, referring_point=static_point, on_chunk=on_chunk,
                             extra_points=extra_points)
        start_obj = objects[0] if objects else self.world.object_position()
        return result, controller, start_obj, objects

    def _scored(self, method, setting, seed, rep, result, controller, points, start_obj, objects, motion,
                dist=None) -> EpisodeOutcome:
        outcome = self._outcome(method, setting, seed, result, controller, points, start_obj, objects, motion, dist)
        outcome.rep = rep
        outcome.slots, outcome.gripper_changes = slot_record(self.policy(method))
        return outcome

    def _outcome(self, method, setting, seed, result, controller, points, start_obj, objects, motion=None,
                 dist=None):
        tcp = np.asarray(result.tcp_positions, dtype=float)
        if dist is not None:
            dist = float(dist)  # tracked at every physics step for this setting's point (run_group)
        elif len(points) == 0:
            dist = None
        elif motion is None and len(points) == 1 and result.min_distance_to_point is not None:
            dist = float(result.min_distance_to_point)  # tracked at every physics step
        else:  # several points, or moving ones: at the control rate
            dist = moving_distance(tcp, np.asarray(result.times, dtype=float), motion or (lambda t: points))
        end_obj = self.world.object_position()
        trace = EpisodeTrace(self.task.kind, tcp, np.asarray(result.target_gripper, dtype=float), start_obj,
                             np.asarray(objects).reshape(-1, 3), end_obj, bool(controller.done),
                             bool(result.task_success), dist is None or dist <= EPSILON_M, float(self.task.dt))
        return EpisodeOutcome(self.task.name, setting, method, int(seed), bool(result.task_success), dist,
                              tcp.astype(np.float32), float(self.task.dt), classify_failure(trace),
                              grasp_offset(trace), points)


def _static_point(spec):
    """The one static point (3,) of a setting, or None (no point, several, or moving)."""
    points = np.asarray(spec.points, dtype=float).reshape(-1, 3)
    return points[0] if len(points) == 1 and spec.motion is None else None


class MovingPoints:
    """A controller whose referring points move, told where they are as a tracker at the
    control rate would tell policy_node: before every chunk the points are set to motion(t) for
    every `feed_dt_s` since the last chunk, up to now (t = s since the episode's first
    observation). A small move re-targets the same slots (RevPolicy.retarget_m); a jump bigger
    than that between two updates counts as a new point. Each update says when (simulated s),
    so the controller can lead the point (PolicyController, lead_moving_points). (Updating only once per chunk would
    make a point at 10 cm/s jump more than 5 cm across a time-scaled chunk.)

    Args:
        controller: a PolicyController.
        motion: t_s -> (M, 3) points in base_link, m.
        feed_dt_s: period of the position updates, s.
    """

    def __init__(self, controller, motion, feed_dt_s: float = 1.0 / 30.0):
        self.controller, self.motion, self.feed_dt_s = controller, motion, float(feed_dt_s)
        self._t0, self._fed = None, None

    def __getattr__(self, name):
        return getattr(self.controller, name)

    def reset(self, obs) -> None:
        self._t0, self._fed = float(obs.time_s), None
        self.controller.reset(obs)

    def next_chunk(self, obs):
        self._feed_until(float(obs.time_s))
        return self.controller.next_chunk(obs)

    def live_target(self, m: int, pose7, t_s: float):
        """Target m as issued at t_s, the points updated up to then (the tracker runs on while
        the chunk streams, as policy_node's does)."""
        live = getattr(self.controller, 'live_target', None)
        if live is None:
            return pose7
        self._feed_until(float(t_s))
        return live(m, pose7, t_s)

    def _feed_until(self, now: float) -> None:
        if self._t0 is None:
            self._t0 = now
        for ti in self._feed_times(now - self._t0):
            self.controller.set_referring_points(list(self.motion(ti)), t=self._t0 + ti)

    def _feed_times(self, t: float) -> np.ndarray:
        """Update times since the last fed one, every feed_dt_s, ending at t (s)."""
        start = t if self._fed is None else self._fed
        n = max(1, int(np.ceil((t - start) / self.feed_dt_s - 1e-9)))
        self._fed = t
        return np.linspace(start, t, n + 1)[1:] if t > start else np.array([t])


def moving_distance(tcp: np.ndarray, times: np.ndarray, motion) -> float:
    """Largest over the points of the closest approach min_t |tcp(t) - p_j(t)| (m).

    Args:
        tcp: (T, 3) tcp positions at the control rate, m.
        times: (T,) their times, s (the first one is the motion's t = 0).
        motion: t_s -> (M, 3) point positions.
    """
    t = np.asarray(times, dtype=float) - float(times[0])
    where = np.stack([np.asarray(motion(ti), dtype=float).reshape(-1, 3) for ti in t])  # (T, M, 3)
    return float(np.linalg.norm(where - np.asarray(tcp)[:, None, :], axis=2).min(axis=0).max())


def _reseed(policy, seed: int) -> None:
    """Reset the sampler noise of a policy (or the policy it wraps) to the scene seed."""
    inner = getattr(policy, 'policy', policy)
    inner.generator.manual_seed(int(seed))


_RUNNER = None


def _worker_init(spec: EvalSpec) -> None:
    global _RUNNER
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    _RUNNER = EpisodeRunner(spec)


def _worker_run(indexed_job):
    indices, job = indexed_job
    return indices, _RUNNER.run_group(job)


def run_in_process(task_name: str, checkpoint, seeds, grid, progress: bool = True, workers: int = 1,
                   dp_checkpoint=None, guidance_scale: float = 0.5, cache_dir='out/cache/expert_paths',
                   repeats: int = 1, ddim_steps: int | None = None, journal=None):
    """Evaluate (method, setting) pairs of `grid` on `seeds` in the in-process path.

    Args:
        task_name: task.
        checkpoint: ReV checkpoint directory.
        seeds: scene seeds.
        grid: (method, setting) pairs.
        progress: tqdm bar with episodes/s.
        workers: worker processes (1 = this process).
        dp_checkpoint: dp_concat checkpoint (for dp_concat, and guided when given).
        guidance_scale: guided's step size.
        cache_dir: expert path cache (None: no disk cache).
        repeats: runs per (method, setting, seed) with different sampler noise (rows then
            count every run; meant for the trajectory figure, not for the tables).
        ddim_steps: DDIM steps of every sampler (None: the checkpoints' own).
        journal: a rev_ros.evaluation.journal.Journal: its finished episodes are not run
            again, and every new one is appended to it as it finishes (None: no journal).

    Returns:
        A list of EpisodeOutcome in (method, setting, seed, rep) order of the grid and seeds.
    """
    from tqdm import tqdm
    spec = EvalSpec(task_name, str(checkpoint), None if dp_checkpoint is None else str(dp_checkpoint),
                    guidance_scale, None if cache_dir is None else str(cache_dir), ddim_steps)
    jobs = [(m, s, int(seed), r) for m, s in grid for seed in seeds for r in range(max(1, repeats))]
    done = {} if journal is None else journal.done
    outcomes = [done.get(job) for job in jobs]
    todo = [i for i, o in enumerate(outcomes) if o is None]
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), unit='ep', disable=not progress,
               desc=f'eval {task_name} ({workers} worker{"s" if workers > 1 else ""})')
    t0 = time.perf_counter()
    groups = [([todo[i] for i in indices], job) for indices, job in group_jobs([jobs[i] for i in todo])]
    try:
        for indices, group in _results(spec, groups, workers):
            for index, outcome in zip(indices, group):
                outcomes[index] = outcome
            if journal is not None:
                journal.append(group)
            bar.update(len(indices))
            bar.set_postfix(method=group[-1].method, setting=group[-1].setting)
    finally:
        bar.close()
    if progress:
        wall = time.perf_counter() - t0
        resumed = f', {len(jobs) - len(todo)} from the journal' if len(todo) < len(jobs) else ''
        print(f'{len(todo)} episodes ({len(groups)} roll-outs) in {wall:.1f} s '
              f'({len(todo) / max(wall, 1e-9):.2f} episodes/s, {workers} workers){resumed}')
    return outcomes


def group_jobs(jobs):
    """[(indices, (method, settings, seed, rep))]: the jobs of a POINT_BLIND method that differ
    only in their setting share one roll-out; every other job is its own group."""
    groups, blind = [], {}
    for index, (m, s, seed, r) in enumerate(jobs):
        if m in POINT_BLIND:
            key = (m, seed, r)
            if key not in blind:
                blind[key] = len(groups)
                groups.append(([], (m, [], seed, r)))
            indices, job = groups[blind[key]]
            indices.append(index)
            job[1].append(s)
        else:
            groups.append(([index], (m, (s,), seed, r)))
    return [(indices, (m, tuple(ss), seed, r)) for indices, (m, ss, seed, r) in groups]


def _results(spec, groups, workers):
    """(indices, [EpisodeOutcome]) as roll-outs finish."""
    if workers <= 1:
        runner = EpisodeRunner(spec)
        try:
            for indices, job in groups:
                yield indices, runner.run_group(job)
        finally:
            runner.close()
        return
    import multiprocessing as mp
    with mp.get_context('spawn').Pool(workers, initializer=_worker_init, initargs=(spec,)) as pool:
        yield from pool.imap_unordered(_worker_run, groups, chunksize=1)


# ------------------------------------------------------------------------------ summary
def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of a binomial proportion; (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def summarise(outcomes, sms_lambda: float):
    """Rows {task, setting, method, episodes, RePR (+ RePR_ci), SuR (+ SuR_ci), SmS, jerk,
    mean_min_distance_m, failures {name: count}} over grouped outcomes."""
    from rev_core import metrics
    groups = {}
    for o in outcomes:
        groups.setdefault((o.task, o.setting, o.method), []).append(o)
    rows = []
    for (task, setting, method), group in groups.items():
        has_point = any(o.min_distance_m is not None for o in group)
        n = len(group)
        dist = np.array([(np.inf if o.min_distance_m is None else o.min_distance_m) if has_point else 0.0
                         for o in group])  # an episode that raised never reached its point
        succ = np.array([o.task_success for o in group], dtype=bool)
        paths = [o.tcp_path for o in group]
        moved = [p for p in paths if len(p) >= 4]  # an episode that raised has no path
        reached = dist <= EPSILON_M
        ok = reached & succ
        failures = {name: 0 for name in FAILURES}
        for o in group:
            if o.failure is not None:
                failures[o.failure] = failures.get(o.failure, 0) + 1
        offsets = [o.grasp_offset_m for o in group if o.failure == 'grasp_missed' and o.grasp_offset_m is not None]
        rows.append({
            'task': task, 'setting': setting, 'method': method, 'episodes': n,
            'RePR': float(np.mean(reached)) if has_point else None,
            'RePR_ci': list(wilson_interval(int(reached.sum()), n)) if has_point else None,
            'SuR': float(np.mean(ok)),
            'SuR_ci': list(wilson_interval(int(ok.sum()), n)),
            'SmS': (float(np.mean([metrics.smoothness(p, sms_lambda) for p, k in zip(paths, ok) if k]))
                    if ok.any() else None),
            'jerk': float(np.mean([metrics.rms_jerk(p, group[0].dt) for p in moved])) if moved else float('nan'),
            'mean_min_distance_m': float(np.mean(dist[np.isfinite(dist)])) if has_point and np.isfinite(dist).any()
            else None,
            'wall_s_per_episode': float(np.mean([o.wall_s for o in group])),
            'failures': {k: v for k, v in failures.items() if v},
            'mean_grasp_miss_offset_m': float(np.mean(offsets)) if offsets else None,
        })
    return rows


def _pct(x):
    return '-' if x is None else f'{100 * x:.0f}%'


def _pct_ci(x, ci):
    return '-' if x is None else f'{100 * x:.0f}% ({100 * ci[0]:.0f}-{100 * ci[1]:.0f})'


def _failures(counts: dict, grasp_offset_m=None) -> str:
    """'grasp 6 (2.1 cm) point 1': counts per failure, the mean tcp-object offset of the missed grasps."""
    short = {'grasp_missed': 'grasp', 'dropped': 'drop', 'placed_outside_target': 'place', 'time_out': 'time',
             'point_missed': 'point', 'other': 'other', 'error': 'error'}
    parts = []
    for k, v in counts.items():
        extra = f' ({100 * grasp_offset_m:.1f} cm)' if k == 'grasp_missed' and grasp_offset_m is not None else ''
        parts.append(f'{short.get(k, k)} {v}{extra}')
    return ' '.join(parts) or '-'


def markdown_table(rows) -> str:
    """The rows as a Markdown table (RePR and SuR with their Wilson 95% intervals; failures as counts,
    grasp misses with their mean tcp-object offset when the gripper closed)."""
    lines = ['| task | setting | method | episodes | RePR (95% CI) | SuR (95% CI) | SmS | RMS jerk (m/s^3) '
             '| mean min dist (cm) | failures |',
             '|---|---|---|---:|---:|---:|---:|---:|---:|---|']
    for r in rows:
        sms = '-' if r['SmS'] is None or not np.isfinite(r['SmS']) else f'{r["SmS"]:.4f}'
        dist = '-' if r['mean_min_distance_m'] is None else f'{100 * r["mean_min_distance_m"]:.1f}'
        lines.append(f'| {r["task"]} | {r["setting"]} | {r["method"]} | {r["episodes"]} | '
                     f'{_pct_ci(r["RePR"], r.get("RePR_ci") or (0, 1))} | {_pct_ci(r["SuR"], r.get("SuR_ci") or (0, 1))} | '
                     f'{sms} | {r["jerk"]:.2f} | {dist} | '
                     f'{_failures(r.get("failures", {}), r.get("mean_grasp_miss_offset_m"))} |')
    return '\n'.join(lines)


def outcome_records(outcomes):
    """JSON-friendly dicts of the outcomes (paths in the sidecar, see `save_paths`)."""
    out = []
    for o in outcomes:
        d = {k: v for k, v in asdict(o).items() if k not in ('tcp_path', 'points')}
        d['points'] = np.asarray(o.points).tolist()
        out.append(d)
    return out


def path_key(method: str, setting: str, seed: int, rep: int = 0) -> str:
    """Key of an episode's tcp path in the paths sidecar ('method|setting|seed', '|rep' for rep > 0)."""
    return f'{method}|{setting}|{int(seed)}' + (f'|{int(rep)}' if rep else '')


def save_paths(path, outcomes) -> None:
    """Write every tcp path (T, 3) and the points (M, 3) into an .npz sidecar."""
    arrays = {}
    for o in outcomes:
        key = path_key(o.method, o.setting, o.seed, o.rep)
        arrays['tcp:' + key] = np.asarray(o.tcp_path, dtype=np.float32)
        arrays['points:' + key] = np.asarray(o.points, dtype=np.float32).reshape(-1, 3)
    np.savez_compressed(path, **arrays)
