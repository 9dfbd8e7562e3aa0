"""Scripted expert: plan shape and smoothness, and real success through the IK + Ruckig servo."""
import numpy as np
import pytest

from rev_ros.rollout.inprocess import ExpertController, run_episode
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.arm.servo import ArmServo, ServoConfig
from sim_bridge.expert import ScriptedExpert, tool_rotation
from sim_bridge.tasks import load_task
from sim_bridge.world import SimWorld

TASKS = ('pick_place', 'lift', 'push')


@pytest.fixture(scope='module')
def servo():
    return ArmServo(ServoConfig(rate_hz=240), PiperKinematics())


def test_tool_rotation_is_a_tilted_right_handed_frame():
    R = tool_rotation([0.0, 1.0, 0.0], np.deg2rad(20.0))
    assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(R[:, 0], [0, 1, 0])
    assert np.isclose(np.degrees(np.arccos(-R[2, 2])), 20.0)
    assert R[0, 2] > 0  # tool axis leans away from the robot (top of the gripper toward the base)


@pytest.mark.parametrize('name', TASKS)
def test_plan_has_exactly_n_smooth_steps(name):
    task = load_task(name)
    world = SimWorld(task)
    world.reset(4)
    plan = ScriptedExpert(task).plan(world.scene_state())
    world.close()
    assert len(plan) == task.N
    poses = np.array([p for p, _ in plan])
    grip = np.array([g for _, g in plan])
    assert np.allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0)
    assert np.all(poses[:, 6] >= 0)
    speed = np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1) / task.dt
    assert speed.max() < 0.6  # m/s: calm enough for the arm's joint limits
    assert np.all((grip >= 0.0) & (grip <= 0.08))
    if name == 'push':
        assert np.all(grip[1:] == 0.0)
    else:
        assert grip[1] == 0.08 and grip.min() == 0.0


def test_plan_starts_at_the_current_pose():
    task = load_task('lift')
    world = SimWorld(task)
    state = world.scene_state()
    plan = ScriptedExpert(task).plan(state)
    world.close()
    assert np.allclose(plan[0][0], state.tcp_pose7)
    assert plan[0][1] == state.gripper_m


@pytest.mark.slow
@pytest.mark.parametrize('name', TASKS)
def test_expert_succeeds_through_the_servo(name, servo):
    world = SimWorld(load_task(name))
    results = [run_episode(world, ExpertController(world), servo, seed, image_every_chunk=False)
               for seed in (11, 12)]
    world.close()
    for r in results:
        assert r.success and r.task_success and r.steps == world.task.N
        assert r.min_distance_to_point is None


@pytest.mark.parametrize('grasp_yaw, follows_yaw', [('object', True), ('tangential', False)])
def test_grasp_yaw_setting(grasp_yaw, follows_yaw):
    import dataclasses
    task = dataclasses.replace(load_task('lift'), grasp_yaw=grasp_yaw)
    world = SimWorld(task)
    world.reset(4)
    state = world.scene_state()
    world.close()
    expert = ScriptedExpert(task)

    def grasp_quat(yaw_deg):
        half = np.deg2rad(yaw_deg) / 2
        obj = np.array([0.25, 0.05, 0.02, 0.0, 0.0, np.sin(half), np.cos(half)])
        plan = expert.plan(dataclasses.replace(state, object_pose7=obj))
        return next(p for p, g in plan if g == 0.0)[3:]  # the pose where the gripper closes
    a, b = grasp_quat(-20.0), grasp_quat(25.0)
    same = abs(abs(np.dot(a, b)) - 1.0) < 1e-9
    assert same != follows_yaw


def test_unknown_grasp_yaw_is_refused():
    import dataclasses
    with pytest.raises(ValueError, match='grasp_yaw'):
        dataclasses.replace(load_task('lift'), grasp_yaw='diagonal')
