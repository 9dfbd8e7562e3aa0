"""SimWorld: configuration files, determinism, camera geometry and the tasks' success rules."""
import dataclasses

import numpy as np
import pytest

from sim_bridge.command import CommandError, check_command
from sim_bridge.tasks import TaskConfig, load_task, task_names
from sim_bridge.world import SimWorld

TASKS = ('pick_place', 'lift', 'push')


@pytest.fixture(scope='module')
def worlds():
    ws = {name: SimWorld(load_task(name)) for name in TASKS}
    yield ws
    for w in ws.values():
        w.close()


@pytest.mark.parametrize('name', TASKS)
def test_task_yaml_is_complete_and_consistent(name):
    task = load_task(name)
    assert task.name == name and task.kind == name
    assert task.N == (task.N1 - 1) * (task.N2 - 1) + 1
    assert abs(task.dt - 1 / 30) < 1e-12
    assert task.max_episode_s >= task.duration_s
    via = load_task(name + '-via')
    assert via.via and via.name == name + '-via' and not task.via
    assert set(task_names()) >= set(TASKS)


def test_task_config_rejects_bad_horizons():
    with pytest.raises(ValueError):
        TaskConfig(name='x', kind='lift', N=100, N1=16, N2=9)
    with pytest.raises(ValueError):
        TaskConfig(name='x', kind='juggle', N=121, N1=16, N2=9)


def _drive(world, seed, n_steps=240):
    world.reset(seed)
    out = []
    for k in range(n_steps):
        q = np.array(world.sim.home_q) + 0.3 * np.sin(k / 60.0) * np.array([1, 0.3, -0.3, 0.5, 0.2, 1])
        world.apply_command(np.append(q, 0.08 if k < 120 else 0.0))
        world.step()
        st = world.state()
        out.append(np.concatenate([st.q6, st.qd6, [st.gripper_m], world.object_pose()]))
    return np.array(out)


def test_same_seed_and_commands_give_same_trajectory(worlds):
    w = worlds['lift']
    a = _drive(w, 5)
    b = _drive(w, 5)
    assert np.array_equal(a, b)
    other = SimWorld(load_task('lift'))
    c = _drive(other, 5)
    other.close()
    assert np.max(np.abs(a - c)) <= 1e-9
    w.reset(6)
    assert not np.allclose(w.object_position(), (w.reset(5), w.object_position())[1])


def test_layout_is_seeded_and_in_the_workspace(worlds):
    for name, w in worlds.items():
        task = w.task
        for seed in range(20):
            w.reset(seed)
            obj = w.object_position()
            r = np.hypot(obj[0], obj[1])
            assert task.object_radius_m[0] - 1e-9 <= r <= task.object_radius_m[1] + 1e-9
            goal = w.goal_position()
            if name == 'lift':
                assert goal is None
            else:
                d = np.linalg.norm(goal[:2] - obj[:2])
                assert task.goal_distance_m[0] - 1e-9 <= d <= task.goal_distance_m[1] + 1e-9


def test_arm_holds_home_and_respects_limits(worlds):
    w = worlds['lift']
    w.reset(0)
    w.apply_command([9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 1.0])
    w.step(480)
    st = w.state()
    assert np.all(st.q6 <= w.upper + 1e-3) and np.all(st.q6 >= w.lower - 1e-3)
    assert st.gripper_m <= 0.08 + 1e-4


def test_camera_intrinsics_and_deprojection(worlds):
    w = worlds['lift']
    w.reset(3)
    cam = w.camera
    rgb, depth = w.render()
    assert rgb.shape == (cam.height, cam.width, 3) and rgb.dtype == np.uint8
    assert depth.shape == (cam.height, cam.width) and depth.dtype == np.float32
    R = cam.base_T_camera[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)
    top = w.object_position() + np.array([0.0, 0.0, 0.5 * w.task.object_size_m])
    u, v, _ = cam.project(top)
    ui, vi = int(round(u)), int(round(v))
    assert 0 <= ui < cam.width and 0 <= vi < cam.height
    assert rgb[vi, ui, 0] > 150 and rgb[vi, ui, 1] < 90  # the red cube is where projection says
    point = cam.deproject(ui, vi, depth[vi, ui])
    assert np.linalg.norm(point - top) < 0.01
    table = cam.deproject(5, cam.height - 5, depth[cam.height - 5, 5])
    assert abs(table[2]) < 0.005  # a table pixel deprojects onto z = 0


def test_camera_is_cheap(worlds):
    import time
    w = worlds['pick_place']
    w.render()
    t0 = time.perf_counter()
    for _ in range(10):
        w.render()
    assert (time.perf_counter() - t0) / 10 < 0.05


def test_pick_place_success_rule(worlds):
    w = worlds['pick_place']
    w.reset(1)
    assert not w.task_success()  # cube starts off the plate
    goal = w.goal_position()
    w.place_object(goal + np.array([0.0, 0.0, w.goal_top_z + 0.02]))
    w.step(60)
    assert w.task_success()
    w.apply_command(np.append(w.sim.home_q, 0.0))  # close the gripper: no longer 'open'
    w.step(240)
    assert not w.task_success()
    w.apply_command(np.append(w.sim.home_q, 0.08))
    w.place_object(goal + np.array([w.task.goal_radius_m + 0.03, 0.0, 0.02]))
    w.step(240)
    assert not w.task_success()


def test_lift_success_rule(worlds):
    w = worlds['lift']
    w.reset(1)
    assert not w.task_success()
    w.place_object(w.object_position() + np.array([0.0, 0.0, 0.2]))
    assert w.task_success()  # checked the instant it is above the height
    w.step(240)
    assert not w.task_success()  # it fell back onto the table


def test_push_success_rule(worlds):
    w = worlds['push']
    w.reset(2)
    assert not w.task_success()
    w.place_object(w.goal_position() + np.array([0.0, 0.0, 0.02]))
    w.step(30)
    assert w.task_success()


def test_check_command_rejects_and_clamps():
    lo, hi = -np.ones(6), np.ones(6)
    with pytest.raises(CommandError):
        check_command([0.0] * 6, lo, hi)
    with pytest.raises(CommandError):
        check_command([0.0] * 6 + [np.nan], lo, hi)
    cmd = check_command([2.0, 0, 0, 0, 0, 0, 0.5], lo, hi)
    assert cmd.clamped and cmd.q7[0] == 1.0 and cmd.q7[6] == 0.08 and 'joint1' in cmd.message
    names = ['gripper', 'joint6', 'joint5', 'joint4', 'joint3', 'joint2', 'joint1']
    cmd = check_command([0.04, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1], lo, hi, names)
    assert np.allclose(cmd.q7, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.04]) and not cmd.clamped
    assert dataclasses.is_dataclass(cmd)
