"""Synthetic demonstrations of known shape, for tests and benchmarks (no simulator needed).

An arc from a start pose to a goal: x and y go linearly from start to goal while z rises
by `lift_m * sin(pi s)`; the tool points down (180 deg about x, i.e. qw ~ 0) with a small
yaw change; the gripper closes after 60 % of the motion. Each image shows a bright square
at a pixel position that encodes the goal, so the goal is observable.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from rev_core.dataset import Demonstration

START = np.array([0.25, -0.10, 0.20])
GOAL = np.array([0.40, 0.10, 0.10])


def arc_positions(start: np.ndarray, goal: np.ndarray, s: np.ndarray, lift_m: float) -> np.ndarray:
    """(len(s), 3) arc points at progress s in [0, 1]."""
    p = start[None] + s[:, None] * (goal - start)[None]
    p[:, 2] += lift_m * np.sin(np.pi * s)
    return p


def goal_image(goal: np.ndarray, size: int) -> np.ndarray:
    """(size, size, 3) uint8 image with a square whose position encodes the goal's x, y."""
    img = np.full((size, size, 3), 40, dtype=np.uint8)
    u = int(np.clip((goal[1] + 0.3) / 0.6, 0, 1) * (size - 8))
    v = int(np.clip((goal[0] - 0.2) / 0.4, 0, 1) * (size - 8))
    img[v:v + 8, u:u + 8] = (230, 200, 60)
    return img


def make_demo(rng: np.random.Generator, steps: int = 140, goal_jitter_m: float = 0.03,
              lift_m: float = 0.12, image_size: int = 32, dt: float = 1 / 30) -> Demonstration:
    """One arc demonstration with a jittered goal.

    Args:
        rng: random generator.
        steps: recorded poses T.
        goal_jitter_m: uniform goal jitter half-width, m.
        lift_m: arc height, m.
        image_size: side of the square images, px.
        dt: recording period, s.

    Returns:
        the Demonstration (images at every 3rd pose stamp).
    """
    goal = GOAL + rng.uniform(-goal_jitter_m, goal_jitter_m, 3)
    s = 0.5 - 0.5 * np.cos(np.pi * np.linspace(0, 1, steps))  # smooth start and stop
    pos = arc_positions(START, goal, s, lift_m)
    rot = Rotation.from_euler('xyz', np.stack([np.full(steps, np.pi), np.zeros(steps), 0.3 * s], 1))
    tcp = np.concatenate([pos, rot.as_quat()], 1)
    times = np.arange(steps) * dt
    gripper = (s > 0.6).astype(float)
    image_times = times[::3]
    images = np.stack([goal_image(goal, image_size)] * len(image_times))
    return Demonstration(times, tcp, gripper, image_times, images)


def make_demos(n: int, seed: int = 0, **kwargs) -> list[Demonstration]:
    """n demonstrations from `make_demo` with a seeded generator."""
    rng = np.random.default_rng(seed)
    return [make_demo(rng, **kwargs) for _ in range(n)]


def tiny_config(n1: int = 8, n2: int = 5, steps: int = 300):
    """A very small RevConfig for tests and quick experiments on CPU."""
    from rev_core.config import RevConfig
    cfg = RevConfig.from_dict({
        'trajectory': {'n1': n1, 'n2': n2},
        'encoder': {'image_size': 32, 'channels': [4, 8, 8], 'proprio_hidden': 32, 'feature_dim': 64},
        'global_head': {'width': 64, 'layers': 2, 'heads': 4},
        'local_head': {'width': 64, 'layers': 1, 'heads': 4},
        'slot_transformer': {'width': 32, 'layers': 1, 'heads': 4},
        'diffusion': {'train_steps': 50, 'ddim_steps': 8},
        'recipe': {'blend_half_window': 2 * (n2 - 1)},
        'train': {'steps': steps, 'batch_size': 32, 'lr': 2e-3, 'warmup_steps': 30,
                  'ema_decay': 0.99, 'log_every': 25, 'checkpoint_every': 10_000},
    })
    return cfg
