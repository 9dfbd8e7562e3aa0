"""The scene facts behind the evaluation settings: IK reachability and the expert's tcp path.

`sim_bridge.referring_points` holds the settings registry but may not import rev_ros, so the
two facts that need the arm model or the rollout come from here as callbacks:

* `Reachability`: the project's IK (`rev_ros.arm.ik_solver`) reaches a point within 1 mm with
  every tcp orientation the task uses (the initial one and the expert's approach one).
* `ExpertPaths`: the scripted expert's executed tcp path for (task, seed), run through
  `rev_ros.rollout.inprocess.run_episode` + `ExpertController` once and cached on disk
  (`out/cache/expert_paths/<task>-<key>/<seed>.npy`, key = hash of the task and expert config).
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sim_bridge.referring_points import SceneFacts, make_setting

CACHE_DIR = Path('out/cache/expert_paths')
REACH_TOLERANCE_M = 1e-3


@dataclass
class Reachability:
    """p (3,) -> bool: the IK reaches p within tol_m for every orientation, from q_seed.

    Args:
        solver: rev_ros.arm.ik_solver.IkSolver.
        quats: (K, 4) tcp orientations xyzw.
        q_seed: (6,) joint start of the IK, rad.
        tol_m: position tolerance, m.
    """

    solver: object
    quats: np.ndarray
    q_seed: np.ndarray
    tol_m: float = REACH_TOLERANCE_M

    def __call__(self, point) -> bool:
        return all(self.error(point, q) <= self.tol_m for q in self.quats)

    def error(self, point, quat) -> float:
        """Position error (m) of the IK for (point, quat); inf when the orientation is missed."""
        res = self.solver.solve(np.asarray(point, dtype=float), np.asarray(quat, dtype=float), self.q_seed)
        if res.rotation_error_rad > self.solver.cfg.reach_rotation_rad:
            return float('inf')
        return float(res.position_error_m)


def task_orientations(world) -> np.ndarray:
    """(2, 4) the initial tcp orientation and the expert's approach orientation of the scene."""
    from sim_bridge.expert import ScriptedExpert
    plan = ScriptedExpert(world.task).plan(world.scene_state())
    return np.stack([world.tcp_pose()[3:], plan[len(plan) // 4][0][3:]])


class ExpertPaths:
    """Executed tcp paths (T, 3) of the scripted expert per seed, cached on disk.

    Args:
        task: TaskConfig.
        cache_dir: root of the cache (None: no disk cache).
    """

    def __init__(self, task, cache_dir: Path | None = CACHE_DIR):
        from sim_bridge.expert import ExpertConfig
        key = hashlib.sha1(repr((task, ExpertConfig())).encode()).hexdigest()[:10]
        self.task = task
        self.dir = None if cache_dir is None else Path(cache_dir) / f'{task.name}-{key}'
        self.runs = 0

    def get(self, world, seed: int) -> np.ndarray:
        """The path of `seed` (resets `world` when it has to run the expert)."""
        path = None if self.dir is None else self.dir / f'{int(seed)}.npy'
        if path is not None and path.is_file():
            return np.load(path)
        tcp = self._run(world, seed)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f'.{os.getpid()}.tmp.npy')
            np.save(tmp, tcp)
            tmp.replace(path)
        return tcp

    def _run(self, world, seed: int) -> np.ndarray:
        from rev_ros.arm.kinematics import PiperKinematics
        from rev_ros.arm.servo import ArmServo, ServoConfig
        from rev_ros.rollout.inprocess import ExpertController, run_episode
        servo = ArmServo(ServoConfig(rate_hz=world.sim.physics_hz), PiperKinematics())
        self.runs += 1
        result = run_episode(world, ExpertController(world), servo, seed, image_every_chunk=False)
        return np.asarray(result.tcp_positions, dtype=float)


class SceneSettings:
    """Builds the ReferringSetting of a setting for a freshly reset world.

    Args:
        task: TaskConfig of the world.
        cache_dir: expert path cache root (None: no disk cache).
    """

    def __init__(self, task, cache_dir: Path | None = CACHE_DIR):
        from rev_ros.arm.ik_solver import IkSolver, load_ik_config
        from rev_ros.arm.kinematics import PiperKinematics
        self.task = task
        self.solver = IkSolver(PiperKinematics(), load_ik_config())
        self.expert = ExpertPaths(task, cache_dir)
        self._made: dict = {}  # (name, seed) -> ReferringSetting: deterministic per seed, asked per method

    def facts(self, world, seed: int) -> SceneFacts:
        """SceneFacts of `world` just after world.reset(seed)."""
        reach = Reachability(self.solver, task_orientations(world), world.state().q6.copy())
        return SceneFacts(self.task, int(seed), world.tcp_pose().copy(), world.object_position().copy(),
                          world.goal_position(), reach, lambda: self.expert.get(world, seed))

    def setting(self, name: str, world, seed: int):
        """ReferringSetting of `name` for seed, made once per (name, seed) (it depends on nothing
        else); a newly made one leaves `world` reset to seed."""
        key = (name, int(seed))
        if key not in self._made:
            world.reset(seed)
            self._made[key] = make_setting(name, self.facts(world, seed))
            world.reset(seed)
        made = self._made[key]
        return replace(made, points=np.array(made.points, dtype=float, copy=True))  # callers may keep and move them
