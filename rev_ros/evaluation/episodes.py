"""The in-process episodes of `rev eval`: one runner per worker process, the pool, the journal.

Episodes run in worker processes (`workers`); each episode reseeds the policy's sampler with
the scene seed and rebuilds the servo, so outcomes do not depend on the number of workers or
on which worker ran which episode. An episode that raises is scored as a failure of kind
'error' (with the message) instead of ending the run, and every finished roll-out is appended
to a journal (`rev_ros.evaluation.journal`) as it comes, so a crash or Ctrl-C keeps what was
done and `rev eval --resume` runs only the rest.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from rev_ros.evaluation.grid import DP_METHODS, METHODS, POINT_BLIND
from rev_ros.evaluation.moving_points import MovingPoints, moving_distance
from rev_ros.evaluation.outcomes import (EPSILON_M, EpisodeOutcome, EpisodeTrace, classify_failure, grasp_offset,
                                         slot_record)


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
