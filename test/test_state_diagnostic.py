"""The privileged-state DIAGNOSTIC end to end: simulated bags carry the object pose, demonstrations
turn it into (K, 10) states, `rev train` trains `encoder.type: state`, the in-process rollout feeds
it, and the policy node refuses such a checkpoint."""
import subprocess
import sys

import numpy as np
import pytest

from rev_ros.bags import layout, read_episode
from rev_ros.bags.demonstrations import demonstration_from_episode, privileged_states

TINY_STATE = """
encoder: {type: state, proprio_hidden: 16, feature_dim: 32}
global_head: {width: 32, layers: 1, heads: 2}
local_head: {width: 32, layers: 1, heads: 2}
slot_transformer: {width: 32, layers: 1, heads: 2}
diffusion: {ddim_steps: 2}
train: {batch_size: 4, warmup_steps: 1, log_every: 1, checkpoint_every: 1000}
labels: commanded
"""


def rev(*args, timeout=400):  # a guard against hangs on a loaded machine, not a speed check
    proc = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', *args], capture_output=True, text=True,
                          timeout=timeout)
    return proc.returncode, proc.stdout + proc.stderr


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    out = tmp_path_factory.mktemp('state_bags')
    rc, text = rev('record-demos', '--task', 'pick_place', '--episodes', '2', '--out', str(out), '--no-depth')
    assert rc == 0, text
    return out


def test_bags_carry_the_object_pose_and_goal(bags):
    from rosbags.highlevel import AnyReader
    bag = sorted(p for p in bags.iterdir() if p.is_dir())[0]
    with AnyReader([bag]) as reader:  # a plain rosbag2 topic any tool reads
        assert {c.topic: c.msgtype for c in reader.connections}[layout.OBJECT_POSE] == layout.POSE_TYPE
    log = read_episode(bag)
    assert log.object_poses.shape == (len(log.object_times), 7) and len(log.object_times) == len(log.image_times)
    np.testing.assert_allclose(np.linalg.norm(log.object_poses[:, 3:], axis=1), 1.0, atol=1e-6)
    goal = np.asarray(log.metadata['goal_position'])
    assert goal.shape == (3,) and goal[2] < 0.05  # the plate lies on the table
    # the cube starts on the table and ends on the plate (a successful expert episode)
    assert log.object_poses[0, 2] < 0.05
    assert np.linalg.norm(log.object_poses[-1, :2] - goal[:2]) < 0.06

    demo = demonstration_from_episode(log, _kin(), labels='commanded')
    assert demo.states.shape == (len(demo.image_times), 10)
    np.testing.assert_allclose(demo.states[:, 7:], np.broadcast_to(goal, (len(demo.states), 3)))
    np.testing.assert_allclose(demo.states[0, :7], log.object_poses[0])


def test_no_object_pose_means_no_state():
    from helpers.synthetic_episode import synthetic_log
    log = synthetic_log()
    assert log.object_poses is None and privileged_states(log, log.image_times) is None


@pytest.mark.slow
def test_train_and_roll_out_the_state_diagnostic(bags, tmp_path):
    (tmp_path / 'tiny.yaml').write_text(TINY_STATE)
    ckpt = tmp_path / 'ckpt'
    rc, text = rev('train', '--task', 'pick_place', '--bags', str(bags), '--out', str(ckpt), '--config',
                   str(tmp_path / 'tiny.yaml'), '--steps', '3', '--seed', '1')
    assert rc == 0, text

    from rev_core.policy import Observation, RevPolicy
    from rev_ros.arm.kinematics import PiperKinematics
    from rev_ros.arm.servo import ArmServo, ServoConfig
    from rev_ros.rollout.inprocess import observe, run_episode
    from rev_ros.rollout.policy_controller import PolicyController
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    policy = RevPolicy.from_checkpoint(ckpt)
    assert policy.cfg.encoder.type == 'state'
    world = SimWorld(load_task('pick_place'))
    try:
        obs = observe(world)
        np.testing.assert_allclose(obs.state[:7], world.object_pose())
        with pytest.raises(ValueError, match='simulator state'):
            policy.reset(obs.tcp_pose, 0.0)
            policy.step(Observation(obs.rgb, obs.tcp_pose, 0.0))  # a live camera frame is not enough
        servo = ArmServo(ServoConfig(rate_hz=world.sim.physics_hz), PiperKinematics())
        result = run_episode(world, PolicyController(policy), servo, seed=10000, max_steps=20)
        assert result.steps == 20 and np.all(np.isfinite(result.tcp_positions))
    finally:
        world.close()

    rc, text = rev_node(ckpt)
    assert rc == 1 and 'DIAGNOSTIC' in text and 'Traceback' not in text


def rev_node(ckpt):
    proc = subprocess.run([sys.executable, '-m', 'rev_ros.nodes.policy_node', '--ros-args', '-p',
                           f'checkpoint:={ckpt}'], capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stdout + proc.stderr


def _kin():
    from rev_ros.arm.kinematics import PiperKinematics
    return PiperKinematics()
