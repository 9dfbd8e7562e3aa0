"""In-process rollout: recording, chunking, referring points, step limits and speed."""

import numpy as np
import pytest

from rev_ros.rollout.inprocess import ExpertController, SimObservation, run_episode
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.arm.servo import ArmServo, ServoConfig
from sim_bridge.referring_points import episode_via_point, infeasible_points
from sim_bridge.tasks import load_task
from sim_bridge.world import SimWorld


@pytest.fixture(scope='module')
def servo():
    return ArmServo(ServoConfig(rate_hz=240), PiperKinematics())


@pytest.fixture(scope='module')
def lift_world():
    w = SimWorld(load_task('lift'))
    yield w
    w.close()


@pytest.mark.slow
def test_recorded_episode_holds_every_stream(lift_world, servo):
    task = lift_world.task
    r = run_episode(lift_world, ExpertController(lift_world), servo, 3, record=True)
    log = r.log
    duration = task.N * task.dt
    assert r.steps == task.N and r.tcp_positions.shape == (task.N + 1, 3) and r.times.shape == (task.N + 1,)
    assert np.allclose(np.diff(r.times), task.dt)
    assert abs(len(log.joint_times) - duration * 120) <= 2
    assert abs(len(log.image_times) - duration * 30) <= 2
    assert log.rgb.shape[1:] == (128, 128, 3) and log.rgb.dtype == np.uint8
    assert log.depth.shape == log.rgb.shape[:3]
    assert log.q.shape == (len(log.joint_times), 6) and log.cmd.shape == (len(log.cmd_times), 7)
    assert np.allclose(np.diff(log.image_times), 1 / 30)
    assert log.camera.k.shape == (3, 3) and log.camera.base_T_camera.shape == (4, 4)
    assert log.metadata['task'] == 'lift' and log.metadata['seed'] == 3
    assert log.metadata['success'] == r.success
    # closed on the cube: across its 4 cm faces up to its 5.7 cm diagonal (tangential grasp_yaw)
    assert log.gripper.min() < 0.06
    assert not np.array_equal(log.rgb[0], log.rgb[-1])  # the arm moved in the images


@pytest.mark.slow
def test_chunked_controller_gives_the_same_trajectory(lift_world, servo):
    whole = run_episode(lift_world, ExpertController(lift_world), servo, 5, image_every_chunk=False)
    seen = []
    chunked = run_episode(lift_world, ExpertController(lift_world, chunk_steps=8), servo, 5,
                          on_chunk=lambda chunk, obs: seen.append((len(chunk), obs)))
    assert np.array_equal(whole.tcp_positions, chunked.tcp_positions)
    assert len(seen) == int(np.ceil(lift_world.task.N / 8))
    obs = seen[1][1]
    assert isinstance(obs, SimObservation) and obs.rgb.shape == (128, 128, 3) and obs.q.shape == (6,)
    assert np.isclose(obs.time_s, 8 * lift_world.task.dt)


@pytest.mark.slow
def test_referring_point_success_needs_the_point(servo):
    world = SimWorld(load_task('lift-via'))
    r = run_episode(world, ExpertController(world), servo, 2, image_every_chunk=False)
    auto = (world.reset(2), episode_via_point(world, 2))[1]
    on_path = r.tcp_positions[40]
    hit = run_episode(world, ExpertController(world), servo, 2, referring_point=on_path, image_every_chunk=False)
    far = run_episode(world, ExpertController(world), servo, 2, image_every_chunk=False,
                      referring_point=infeasible_points(world.object_position())['out_of_reach'])
    world.close()
    assert r.min_distance_to_point is not None and auto[2] >= 0.05
    assert hit.task_success and hit.success and hit.min_distance_to_point < 0.01
    assert far.task_success and not far.success and far.min_distance_to_point > 1.0


def test_max_steps_and_empty_controller(lift_world, servo):
    short = run_episode(lift_world, ExpertController(lift_world), servo, 0, max_steps=10, image_every_chunk=False)
    assert short.steps == 10 and not short.success

    class Idle:
        def reset(self, obs):
            self.obs = obs

        def next_chunk(self, obs):
            return []

    idle = Idle()
    r = run_episode(lift_world, idle, servo, 0)
    assert r.steps == 0 and idle.obs.rgb.shape == (128, 128, 3) and r.tcp_positions.shape == (1, 3)


def test_time_scaling_extends_the_step_limit(lift_world, servo):
    """Targets a controller adds by slowing down (added_steps) do not count against the limit."""
    hold = lift_world.tcp_pose().copy()

    class Slowing:
        """Holds the start pose in chunks of 8, and reports 4 of every 8 as added by time scaling."""

        def reset(self, obs):
            self.added_steps, self.chunks = 0, 0

        def next_chunk(self, obs):
            self.chunks += 1
            if self.chunks > 10:
                return []
            self.added_steps += 4
            return [(hold, 0.08)] * 8

    r = run_episode(lift_world, Slowing(), servo, 0, max_steps=60)
    assert r.steps == 80   # 10 chunks of 8: the 40 added targets extended the 60-step limit
    r = run_episode(lift_world, Slowing(), servo, 0, max_steps=20)
    assert r.steps < 80


def test_a_referring_anchor_is_issued_again_until_the_arm_has_reached_it(lift_world, servo):
    """A chunk that jumps 12 cm in one target and marks it as a referring anchor (reach_index):
    the rollout issues it again until the tcp is within the tolerance (the waits extending the
    step limit), and without the mark goes straight on."""
    from rev_ros.rollout.reach_hold import ReachHold
    lift_world.reset(0)
    start = lift_world.tcp_pose().copy()
    far = start.copy()
    far[2] += 0.12

    class Jump:
        def __init__(self, mark):
            self.mark, self.cfg = mark, type('Cfg', (), {'reach': ReachHold(0.005, 2.0)})()

        def reset(self, obs):
            self.chunks, self.reach_index = 0, None

        def next_chunk(self, obs):
            self.chunks += 1
            if self.chunks > 1:
                return []
            self.reach_index = 0 if self.mark else None
            return [(far, 0.08), (start, 0.08)]

    waited = run_episode(lift_world, Jump(True), servo, 0, max_steps=2, image_every_chunk=False)
    straight = run_episode(lift_world, Jump(False), servo, 0, max_steps=2, image_every_chunk=False)
    assert straight.steps == 2
    gaps = np.linalg.norm(waited.tcp_positions - far[:3], axis=1)
    assert waited.steps > 5 and waited.targets.shape[0] == waited.steps  # issued again, within the limit
    assert np.all(waited.targets[:-1, :3] == far[:3]) and np.array_equal(waited.targets[-1], start)
    assert gaps[-2] <= 0.005 < gaps[-3]   # it went on at the first sample within the tolerance
    assert np.linalg.norm(straight.tcp_positions - far[:3], axis=1).min() > 0.05
