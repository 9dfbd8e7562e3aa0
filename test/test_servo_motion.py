"""JointTrajectoryGenerator: position limits kept by braking (Ruckig ignores them), stop, limits file."""
import numpy as np
import pytest

from rev_ros.arm import robot
from rev_ros.arm.motion import (JointTrajectoryGenerator, MotionLimits, braking_travel_bound,
                                 load_motion_limits)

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


def test_limits_stay_below_the_urdf_and_are_validated():
    limits = load_motion_limits()
    assert limits.dof == 6
    assert np.all(np.asarray(limits.max_velocity) <= robot.ARM_MAX_VELOCITY)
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


def test_braking_travel_bound_covers_ruckig_braking():
    """The closed-form bound that skips the exact check is never below Ruckig's real braking travel."""
    from ruckig import ControlInterface, InputParameter, Result, Ruckig, Synchronization, Trajectory
    limits = load_motion_limits()
    vmax, amax = np.asarray(limits.max_velocity), np.asarray(limits.max_acceleration)
    rng = np.random.default_rng(3)
    otg, traj = Ruckig(6), Trajectory(6)
    for _ in range(300):
        qd = rng.uniform(-1.0, 1.0, 6) * vmax * rng.choice([0.0, 0.01, 1.0])
        qdd = rng.uniform(-1.0, 1.0, 6) * amax * rng.choice([0.0, 0.1, 1.0])
        inp = InputParameter(6)
        inp.max_velocity, inp.max_acceleration = list(vmax), list(amax)
        inp.max_jerk = list(limits.max_jerk)
        inp.control_interface, inp.synchronization = ControlInterface.Velocity, Synchronization.No
        inp.current_position, inp.current_velocity = [0.0] * 6, list(qd)
        inp.current_acceleration = list(qdd)
        inp.target_velocity, inp.target_acceleration = [0.0] * 6, [0.0] * 6
        assert otg.calculate(inp, traj) in (Result.Working, Result.Finished)
        travel = np.max([np.abs(traj.at_time(float(t))[0])
                         for t in np.linspace(0.0, traj.duration, 200)], axis=0)
        bound = braking_travel_bound(qd, qdd, limits.max_acceleration, limits.max_jerk)
        assert np.all(travel <= bound + 1e-9), (qd, qdd, travel, bound)


def test_fast_braking_check_agrees_with_the_exact_one():
    """Far from the limits the shortcut answers; wherever it says 'safe', the sampled check agrees."""
    limits = load_motion_limits()
    gen = JointTrajectoryGenerator(limits, robot.ARM_LOWER, robot.ARM_UPPER, DT)
    rng = np.random.default_rng(4)
    shortcut = 0
    for _ in range(300):
        q = rng.uniform(gen.lower, gen.upper)
        qd = rng.uniform(-1.0, 1.0, 6) * np.asarray(limits.max_velocity)
        qdd = rng.uniform(-1.0, 1.0, 6) * np.asarray(limits.max_acceleration)
        reach = braking_travel_bound(qd, qdd, limits.max_acceleration, limits.max_jerk)
        fast = bool(np.all(q - reach > gen.lower) and np.all(q + reach < gen.upper))
        shortcut += fast
        if fast:  # the exact check must agree; run it without the shortcut
            gen._write_current(gen._brake_inp, q, qd, qdd)
            gen._brake_inp.target_velocity = gen._zero
            gen._brake_inp.target_acceleration = gen._zero
            gen._brake_otg.calculate(gen._brake_inp, gen._brake_traj)
            ps = [gen._brake_traj.at_time(float(t))[0]
                  for t in np.linspace(0.0, gen._brake_traj.duration, 50)]
            assert np.all(np.asarray(ps) >= gen.lower) and np.all(np.asarray(ps) <= gen.upper)
        assert gen._can_brake_within_limits(q, qd, qdd) or not fast
    assert shortcut > 30  # the shortcut is taken in the common case


def test_ruckig_numerical_error_brakes_instead_of_raising():
    """A state from a `rev eval --task push` run (`out_of_reach`): joint 5 held at its limit, joint 6
    decelerating, a goal 2 mrad away. Ruckig raised RuckigError ('error in step 2 in dof: 5 for t
    sync') out of update(), which killed the evaluation (and would stop ik_node's command loop)."""
    limits = MotionLimits()
    gen = JointTrajectoryGenerator(limits, robot.ARM_LOWER, robot.ARM_UPPER, 1 / 240)
    gen.reset([0.3637796268878081, 1.101208339158192, -0.9520964831204788, 0.3165553118265316,
               1.209999999999994, -1.394012401062919],
              [0.09042907596277713, -0.008873309437974868, -0.07530523642659152, 0.0122255917798426,
               -7.388638554306777e-14, -0.09110916784460785],
              [-2.90251638633475, 0, 1.358975791604204, 0, 0, 3.306523875817766])
    goal = [0.3654525005415694, 1.100827250127193, -0.9536846230127345, 0.3170545351055338, 1.21,
            -1.395686037945053]
    gen.set_target(goal)
    qs, qds, qdds = zip(*[gen.update() for _ in range(480)])
    q, qd, qdd = np.array(qs), np.array(qds), np.array(qdds)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
    assert np.all(np.abs(qd) <= np.asarray(limits.max_velocity) + 1e-9)
    assert np.all(np.abs(qdd) <= np.asarray(limits.max_acceleration) + 1e-6)
    assert np.all(q >= gen.lower - 1e-9) and np.all(q <= gen.upper + 1e-9)
    assert np.all(np.abs(qd[-1]) < 1e-6)  # at rest after 2 s: braked, then (if it could) went to the goal


def test_fallback_braking_step_slows_within_the_acceleration_limit_to_rest(monkeypatch):
    """When Ruckig cannot even compute a braking trajectory, each cycle takes at most
    max_acceleration * dt off every joint's speed, never reverses it, and reaches rest."""
    from rev_ros.arm import motion
    limits = MotionLimits()
    gen = JointTrajectoryGenerator(limits, robot.ARM_LOWER, robot.ARM_UPPER, 1 / 240)
    vmax = np.asarray(limits.max_velocity)
    gen.reset(np.zeros(6), 0.8 * vmax * np.array([1, -1, 1, -1, 1, -1]))
    monkeypatch.setattr(motion, '_ruckig_call', lambda fn, *args: motion.Result.Error)  # every calculation fails
    acc = np.asarray(limits.max_acceleration)
    prev = gen.qd.copy()
    for _ in range(2000):
        q, qd, qdd = gen.update()
        assert np.all(np.abs(qd - prev) <= acc * gen.dt + 1e-12) and np.all(qd * prev >= 0)
        assert np.all(np.abs(qdd) <= acc + 1e-9) and np.all(np.isfinite(q))
        prev = qd
    assert np.all(qd == 0.0)
