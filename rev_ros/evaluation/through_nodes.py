"""`rev eval --ros`: the same episodes as the in-process path, run through the real nodes
(sim_bridge_node, ik_node, policy_node as separate processes over DDS)."""
import argparse
import tempfile

import numpy as np
from tqdm import tqdm

from rev_ros.evaluation.grid import METHODS
from rev_ros.evaluation.outcomes import EPSILON_M, EpisodeOutcome


def _policy_args(checkpoint, method: str) -> list:
    spec = METHODS[method]
    name = spec['method']
    interpolator = name if name in ('linear', 'cubic', 'min_snap') else 'ldh'
    args = ['-p', f'checkpoint:={checkpoint}', '-p', 'auto_start:=false', '-p', f'interpolator:={interpolator}']
    if name not in ('rev', 'linear', 'cubic', 'min_snap'):
        args += ['-p', f'method:={name}']
    if spec.get('tpp_every'):
        args += ['-p', f'tpp_every:={spec["tpp_every"]}']
    return args


def resample(samples, dt: float) -> np.ndarray:
    """(time_s, xyz) samples -> (T, 3) positions on a regular grid of period dt (linear)."""
    if len(samples) < 2:
        return np.array([p for _, p in samples]).reshape(-1, 3)
    t = np.array([s for s, _ in samples]) - samples[0][0]
    xyz = np.array([p for _, p in samples])
    grid = np.arange(0.0, t[-1] + 1e-9, dt)
    return np.stack([np.interp(grid, t, xyz[:, j]) for j in range(3)], axis=1)


def node_overrides(sim_params=(), policy_params=()) -> dict:
    """{node: ['-p', 'name:=value', ...]} of extra parameters (e.g. a RealSense-like camera)."""
    def args(params):
        return [a for p in params for a in ('-p', p)]
    return {'sim_bridge_node': args(sim_params), 'policy_node': args(policy_params)}


def run_ros_episode(task_name: str, seed: int, checkpoint, method: str, point, timeout_s: float = 60.0,
                    extra_args=None):
    """One episode through the nodes; returns (task_success, tcp_path (T, 3)).

    `extra_args` ({node: ros args}, see node_overrides) come after the episode's own parameters."""
    import rclpy
    from rev_runtime.executors import make_executor

    from rev_ros.demo.episode import NODES, run_episode
    from rev_ros.demo.observer import DemoObserver
    from rev_ros.demo.processes import NodeProcesses, ros_env
    ros_args = {'sim_bridge_node': ['-p', f'task:={task_name}', '-p', f'seed:={seed}'], 'ik_node': [],
                'policy_node': _policy_args(checkpoint, method)}
    for name, extra in (extra_args or {}).items():
        ros_args[name] = ros_args[name] + list(extra)
    args = argparse.Namespace(task=task_name, seed=seed, point_delay=0.3, timeout=timeout_s)
    rclpy.init(args=[])  # the command line holds the nodes' NAME:=VALUE overrides, not ROS arguments
    observer = DemoObserver(keep_frames=False)
    executor = make_executor()
    executor.add_node(observer)
    try:
        with tempfile.TemporaryDirectory() as logs, NodeProcesses(logs, ros_env()) as procs:
            for name, module in NODES:
                procs.start(name, module, ros_args[name])
            run_episode(args, observer, executor, procs, point)
        success = str(observer.task_status.get('success_so_far', 'False')).lower() == 'true'
        return success, resample(observer.tcp, 1.0 / 30.0)
    finally:
        executor.shutdown()
        observer.destroy_node()
        rclpy.try_shutdown()


def run_through_nodes(task_name: str, checkpoint, seeds, grid, progress: bool = True, dp_checkpoint=None,
                      extra_args=None):
    """Evaluate (method, setting) pairs on seeds through the nodes; list of EpisodeOutcome.

    dp_concat (and guided, when given) run on `dp_checkpoint` through policy_node's `method`;
    `extra_args` as run_ros_episode.
    """
    from rev_ros.evaluation.settings import SceneSettings
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    task = load_task(task_name)
    world = SimWorld(task)
    settings = SceneSettings(task)
    outcomes = []
    try:
        for method, setting, seed in tqdm([(m, s, x) for m, s in grid for x in seeds], desc='eval --ros',
                                          unit='ep', disable=not progress):
            point = settings.setting(setting, world, seed).point
            name = METHODS[method]['method']
            ckpt = dp_checkpoint if dp_checkpoint and name in ('dp_concat', 'guided') else checkpoint
            success, path = run_ros_episode(task_name, seed, ckpt, method, point, extra_args=extra_args)
            dist = None if point is None or not len(path) else float(np.min(np.linalg.norm(path - point, axis=1)))
            reached = dist is None or dist <= EPSILON_M
            failure = None if success and reached else ('point_missed' if success else 'other')  # no object trace here
            outcomes.append(EpisodeOutcome(task_name, setting, method, seed, success, dist, path, float(task.dt),
                                           failure, None, np.zeros((0, 3)) if point is None else point.reshape(1, 3)))
    finally:
        world.close()
    return outcomes
