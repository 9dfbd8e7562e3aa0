"""A synthetic EpisodeLog for bag and demonstration tests (random but seeded streams)."""
import numpy as np

from rev_ros.arm import robot
from rev_ros.rollout.episode_log import CameraModel, EpisodeLog


def synthetic_log(steps=40, frames=20, size=(24, 32), depth=True, seed=0, t0=2.0, targets=False) -> EpisodeLog:
    """An episode with joint states at 30 Hz, commands offset by 5 ms and frames at 15 Hz.

    Args:
        steps: joint samples T (= commands C).
        frames: camera frames K.
        size: image (H, W).
        depth: record a depth stream.
        seed: random seed.
        t0: time of the first joint sample, s.
        targets: also record commanded tcp targets at 30 Hz (a line ahead of the joints, unit
            quaternions turning about z), stamped at the joint times.
    """
    rng = np.random.default_rng(seed)
    h, w = size
    jt = t0 + np.arange(steps) / 30.0
    q = robot.HOME_Q + 0.2 * np.sin(np.linspace(0, 3, steps))[:, None] * rng.uniform(0.5, 1, 6)
    k = np.array([[50.0, 0, w / 2], [0, 50.0, h / 2], [0, 0, 1]])
    extr = np.eye(4)
    extr[:3, 3] = [0.5, 0.0, 0.6]
    extr[:3, :3] = [[0, -1, 0], [-1, 0, 0], [0, 0, -1]]
    target_times = tcp_targets = None
    if targets:
        yaw = np.linspace(0.0, 0.5, steps)
        target_times = jt.copy()
        tcp_targets = np.column_stack([0.3 + 0.002 * np.arange(steps), np.zeros(steps), np.full(steps, 0.2),
                                       np.zeros(steps), np.zeros(steps), np.sin(yaw / 2), np.cos(yaw / 2)])
    return EpisodeLog(
        target_times=target_times, targets=tcp_targets,
        joint_times=jt, q=q, qd=rng.normal(size=(steps, 6)), gripper=np.linspace(0.08, 0.03, steps),
        cmd_times=jt + 0.005, cmd=np.column_stack([q, np.where(np.arange(steps) < steps // 2, 0.08, 0.0)]),
        image_times=t0 + 0.01 + np.arange(frames) / 15.0,
        rgb=rng.integers(0, 256, (frames, h, w, 3), dtype=np.uint8),
        depth=rng.uniform(0.2, 2.0, (frames, h, w)).astype(np.float32) if depth else None,
        camera=CameraModel(w, h, k, extr), metadata={'task': 'lift', 'seed': seed, 'success': True})
