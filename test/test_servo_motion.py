"""JointTrajectoryGenerator: position limits kept by braking (Ruckig ignores them), stop, limits file."""
import numpy as np
import pytest

from rev_ros.arm import robot
from rev_ros.arm.motion import JointTrajectoryGenerator, MotionLimits, load_motion_limits

DT = 1.0 / 200.0


def _finite_differences(qs):
    vel = np.diff(qs, axis=0) / DT
    acc = np.diff(vel, axis=0) / DT
    return vel, acc, np.diff(acc, axis=0) / DT


def _assert_within(limits, qs, lower, upper):
    assert np.all(qs >= lower - 1e-9) and np.all(qs <= upper + 1e-9)
    for values, bound in zip(_finite_differences(qs), (limits.max_velocity, limits.max_acceleration,
                                                       limits.max_jerk)):
        assert np.all(np.abs(values).max(axis=0) <= np.asarray(bound) * 1.02 + 1e-6)


def test_limits_file_mirrors_dataclass_and_urdf():
    limits = load_motion_limits()
    assert limits.dof == 6
    assert np.all(np.asarray(limits.max_velocity) <= robot.ARM_MAX_VELOCITY)
    assert set(MotionLimits.__dataclass_fields__) == {
        'max_velocity', 'max_acceleration', 'max_jerk', 'position_margin'}
    with pytest.raises(ValueError):
        MotionLimits(max_velocity=(1.0,) * 6, max_acceleration=(1.0,) * 5, max_jerk=(1.0,) * 6)


def test_fast_approach_to_a_limit_never_overshoots():
    limits = load_motion_limits()
    gen = JointTrajectoryGenerator(limits, robot.ARM_LOWER, robot.ARM_UPPER, DT)
    gen.reset(robot.ARM_LOWER + 0.05)
    gen.set_target(robot.ARM_UPPER)  # full speed across the range
    qs = [gen.update()[0] for _ in range(150)]
    # while moving fast, the goal jumps to just inside the near limit: plain Ruckig would overshoot
    gen.set_target(gen.q + 0.9 * (gen.upper - gen.q))
    qs += [gen.update()[0] for _ in range(400)]
    qs = np.array(qs)
    _assert_within(limits, qs, gen.lower, gen.upper)
    assert np.abs(np.diff(qs, axis=0)).max() / DT > 1.0


def test_stop_decelerates_to_rest_within_limits():
    limits = load_motion_limits()
    gen = JointTrajectoryGenerator(limits, robot.ARM_LOWER, robot.ARM_UPPER, DT)
    gen.reset(robot.HOME_Q)
    gen.set_target(robot.HOME_Q + 1.0)
    qs = [gen.update()[0] for _ in range(60)]
    assert not gen.at_rest
    gen.stop()
    qs += [gen.update()[0] for _ in range(200)]
    assert gen.at_rest
    _assert_within(limits, np.array(qs), gen.lower, gen.upper)
    np.testing.assert_allclose(qs[-1], qs[-50], atol=1e-12)


def test_feedforward_velocity_goal_then_brakes():
    limits = load_motion_limits()
    gen = JointTrajectoryGenerator(limits, robot.ARM_LOWER, robot.ARM_UPPER, DT)
    gen.reset(robot.HOME_Q)
    gen.set_target(robot.HOME_Q + 0.3, qd_goal=np.full(6, 0.2))
    qs = [gen.update()[0] for _ in range(400)]
    assert gen.at_rest
    _assert_within(limits, np.array(qs), gen.lower, gen.upper)
