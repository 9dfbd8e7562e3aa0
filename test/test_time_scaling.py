"""time_scale stretches a too-fast segment in time only: the anchor stays exact, every step
keeps to the speed limits, and a slow segment is left as planned."""
import numpy as np

from rev_ros.arm import robot
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.rollout.time_scaling import step_durations, time_scale

DT = 1.0 / 30.0
QUAT = np.array([0.0, 1.0, 0.0, 0.0])


def _segment(start, end, n=8):
    return [(np.concatenate([start + (end - start) * (m / n), QUAT]), 0.08) for m in range(1, n + 1)]


def test_fast_segment_is_stretched_and_ends_exactly_at_the_anchor():
    start, end = np.array([0.25, 0.0, 0.2]), np.array([0.25, 0.17, 0.2])  # 17 cm in 0.27 s
    targets = _segment(start, end)
    out = time_scale(np.concatenate([start, QUAT]), targets, DT, 0.15, dwell=3)
    poses = np.array([np.concatenate([start, QUAT])] + [p for p, _ in out])
    steps = np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1)
    assert len(out) > len(targets) + 3
    assert np.max(steps) <= 0.15 * DT * (1 + 1e-9)
    np.testing.assert_array_equal(out[-4][0], targets[-1][0])  # anchor exact, then the dwell
    assert all(np.array_equal(p, targets[-1][0]) for p, _ in out[-3:])
    assert np.all(np.diff(poses[:len(out) - 2, 1]) > 0)  # the path is followed, no detour


def test_slow_segment_is_unchanged():
    start, end = np.array([0.25, 0.0, 0.2]), np.array([0.25, 0.02, 0.2])
    targets = _segment(start, end)
    out = time_scale(np.concatenate([start, QUAT]), targets, DT, 0.15)
    assert len(out) == len(targets) and all(np.array_equal(a[0], b[0]) for a, b in zip(out, targets))


def test_joint_speed_limits_stretch_more_than_cartesian_alone():
    kin = PiperKinematics()
    q = np.asarray(robot.HOME_Q, dtype=float)
    tcp = kin.fk(q).as_vector()
    end = tcp.copy()
    end[3:] = [0.0, 0.0, 0.0, 1.0]  # a large rotation, no translation
    poses = np.stack([tcp, end])
    cart = step_durations(poses, DT, 0.15)
    joint = step_durations(poses, DT, 0.15, np.linalg.pinv(kin.jacobian(q)), np.full(6, 1.0))
    assert cart[0] == DT and joint[0] > 5 * DT


def test_stretch_is_capped_for_a_point_the_arm_cannot_reach():
    start, end = np.array([0.25, 0.0, 0.2]), np.array([0.25, 0.0, 2.0])  # 1.8 m up in 0.27 s
    targets = _segment(start, end)
    free = time_scale(np.concatenate([start, QUAT]), targets, DT, 0.15)
    capped = time_scale(np.concatenate([start, QUAT]), targets, DT, 0.15, dwell=2, max_stretch=16.0)
    assert len(free) > 16 * len(targets)  # 12 s at 0.15 m/s without the cap
    assert 15 * len(targets) <= len(capped) - 2 <= 16 * len(targets)
    np.testing.assert_array_equal(capped[-3][0], targets[-1][0])  # the anchor is still exact
    heights = np.array([p[2] for p, _ in capped])
    assert np.all(np.diff(heights[:-2]) > 0)  # evenly slower along the same path
