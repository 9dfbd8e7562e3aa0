"""Scripted-expert success rate and speed over many seeds (in-process rollout, real servo)."""
import json
import time
from pathlib import Path

import numpy as np

from rev_ros.rollout.inprocess import ExpertController, run_episode
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.arm.servo import ArmServo, ServoConfig
from sim_bridge.tasks import load_task
from sim_bridge.world import SimWorld


def add_arguments(parser) -> None:
    """Options of `rev bench expert`."""
    parser.add_argument('--task', default='pick_place', help='task name (config/tasks/<task>.yaml)')
    parser.add_argument('--episodes', type=int, default=100, help='number of seeds (0 .. episodes-1)')
    parser.add_argument('--first-seed', type=int, default=0, help='first seed')


def evaluate(task_name: str, episodes: int, first_seed: int = 0) -> dict:
    """Run the expert on `episodes` consecutive seeds.

    Returns:
        dict with task, episodes, successes, success_rate, failed_seeds, mean/max wall s per episode,
        and simulated episode length s.
    """
    task = load_task(task_name)
    world = SimWorld(task)
    servo = ArmServo(ServoConfig(rate_hz=world.sim.physics_hz), PiperKinematics())
    walls, failed = [], []
    for seed in range(first_seed, first_seed + episodes):
        t0 = time.perf_counter()
        result = run_episode(world, ExpertController(world), servo, seed, image_every_chunk=False)
        walls.append(time.perf_counter() - t0)
        if not result.success:
            failed.append(seed)
    world.close()
    n_ok = episodes - len(failed)
    return {'task': task_name, 'episodes': episodes, 'successes': n_ok,
            'success_rate': n_ok / max(episodes, 1), 'failed_seeds': failed,
            'episode_sim_s': task.duration_s, 'wall_s_mean': float(np.mean(walls)),
            'wall_s_max': float(np.max(walls))}


def run(args) -> int:
    """Print the figures and write them to args.out as JSON."""
    figures = evaluate(args.task, args.episodes, args.first_seed)
    print(json.dumps(figures, indent=2))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=2))
    return 0
