"""Replaying a demonstration's action labels through the servo reproduces the demonstration only
when the labels are the commanded targets: the measured path lags the commands through IK + Ruckig,
so streaming it as targets lags twice."""
import numpy as np
import pytest

from rev_core.dataset import fine_actions
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.arm.servo import ArmServo, ServoConfig
from rev_ros.bags.demonstrations import demonstration_from_episode
from rev_ros.rollout.inprocess import ExpertController, run_episode
from sim_bridge.tasks import load_task
from sim_bridge.world import SimWorld

SEED = 10001


class Replay:
    """Streams fixed (N, 8) fine actions once (gripper 1 = closed), sample 0 (the start pose)
    included, as the expert's plan does."""

    def __init__(self, fine):
        self.fine, self.sent = fine, False

    def reset(self, obs):
        self.sent = False

    def next_chunk(self, obs):
        if self.sent:
            return []
        self.sent = True
        return [(a[:7], 0.0 if a[7] >= 0.5 else 0.08) for a in self.fine]  # sample 0 too, as the expert


@pytest.fixture(scope='module')
def rig():
    task = load_task('pick_place')
    world, kin = SimWorld(task), PiperKinematics()
    yield task, world, kin
    world.close()


def _servo(world, kin):
    return ArmServo(ServoConfig(rate_hz=world.sim.physics_hz), kin)


def test_commanded_labels_replay_the_demonstration(rig):
    task, world, kin = rig
    expert = run_episode(world, ExpertController(world), _servo(world, kin), SEED, record=True)
    assert expert.task_success and len(expert.log.targets) == expert.steps
    gaps = {}
    for labels in ('commanded', 'measured'):
        fine = fine_actions(demonstration_from_episode(expert.log, kin, labels=labels), task.N)
        replay = run_episode(world, Replay(fine), _servo(world, kin), SEED)
        n = min(len(replay.tcp_positions), len(expert.tcp_positions))
        gaps[labels] = np.linalg.norm(replay.tcp_positions[:n] - expert.tcp_positions[:n], axis=1)
        if labels == 'commanded':
            assert replay.task_success
    assert np.percentile(gaps['commanded'], 95) < 0.005  # the same executed path, within 5 mm
    assert np.percentile(gaps['measured'], 95) > 3 * np.percentile(gaps['commanded'], 95)
