"""ArmServo under a hostile 30 Hz target stream: limits, smoothness, stale-target stop, statuses."""
import numpy as np
import pytest

from rev_ros.arm import robot
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.arm.motion import load_motion_limits
from rev_ros.arm.servo import (REJECTED, STATUS_HOLDING, STATUS_INVALID_INPUT, STATUS_OUT_OF_WORKSPACE,
                           STATUS_STALE_STOPPING, STATUS_UNREACHABLE, STATUSES, ArmServo,
                           ServoConfig, clamp_gripper)

RATE_HZ = 200.0
TARGET_EVERY = 7  # cycles between targets: 200 / 7 = 28.6 Hz, close to the 30 Hz stream
STREAM_S = 4.0
AFTER_STOP_S = 1.5
REL_TOL = 0.02  # finite differences of the commanded stream vs the configured limits


@pytest.fixture(scope='module')
def kin():
    return PiperKinematics()


def _random_target(rng, kin, q_now):
    """One target of a mixed stream: reachable nearby, random far, NaN, outside the box, bad frame."""
    kind = rng.choice(['near', 'near', 'near', 'far', 'nan', 'outside', 'frame'])
    if kind == 'near':
        q = np.clip(q_now + rng.normal(0.0, 0.25, 6), kin.lower, kin.upper)
        pose = kin.fk(q)
        return kind, pose.position, pose.quaternion_xyzw, robot.BASE_FRAME
    quat = rng.normal(size=4)
    if kind == 'far':  # anywhere in the box, random orientation: often unreachable
        return kind, rng.uniform([-0.6, -0.7, 0.0], [0.7, 0.7, 0.75]), quat, robot.BASE_FRAME
    if kind == 'nan':
        return kind, np.array([0.3, np.nan, 0.2]), quat, robot.BASE_FRAME
    if kind == 'outside':
        return kind, np.array([0.3, 0.0, -0.2]), quat, robot.BASE_FRAME
    return kind, np.array([0.3, 0.0, 0.2]), quat, 'world'


def _run_stream(kin, seed):
    servo = ArmServo(ServoConfig(rate_hz=RATE_HZ), kin)
    servo.reset(robot.HOME_Q)
    rng = np.random.default_rng(seed)
    n_stream, n_total = int(STREAM_S * RATE_HZ), int((STREAM_S + AFTER_STOP_S) * RATE_HZ)
    qs, statuses, verdicts = [], [], []
    for k in range(n_total):
        now = k / RATE_HZ
        if k < n_stream and k % TARGET_EVERY == 0:
            kind, p, quat, frame = _random_target(rng, kin, servo.q_goal)
            verdicts.append((kind, p, servo.set_target(p, quat, now, frame)))
        cmd = servo.update(now)
        qs.append(cmd.q)
        statuses.append(cmd.status)
    return servo, np.array(qs), statuses, verdicts, n_stream


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_commanded_stream_stays_within_limits(kin, seed):
    servo, qs, _, _, _ = _run_stream(kin, seed)
    limits = load_motion_limits()
    assert np.all(qs >= kin.lower - 1e-9) and np.all(qs <= kin.upper + 1e-9)
    dt = 1.0 / RATE_HZ
    vel = np.diff(qs, axis=0) / dt
    acc = np.diff(vel, axis=0) / dt
    jerk = np.diff(acc, axis=0) / dt
    for name, values, bound in (('velocity', vel, limits.max_velocity),
                                ('acceleration', acc, limits.max_acceleration),
                                ('jerk', jerk, limits.max_jerk)):
        peak = np.abs(values).max(axis=0)
        assert np.all(peak <= np.asarray(bound) * (1 + REL_TOL) + 1e-6), f'{name} {peak} > {bound}'
    assert np.abs(vel).max() > 0.3, 'the stream should really move the arm'


def test_stale_target_stops_and_holds(kin):
    servo, qs, statuses, _, n_stream = _run_stream(kin, 3)
    timeout_cycles = int(servo.cfg.target_timeout_s * RATE_HZ)
    after = statuses[n_stream + timeout_cycles + 2:]
    assert after[0] in (STATUS_STALE_STOPPING, STATUS_HOLDING)
    assert after[-1] == STATUS_HOLDING
    first_hold = after.index(STATUS_HOLDING)
    assert all(s == STATUS_HOLDING for s in after[first_hold:])
    held = qs[n_stream + timeout_cycles + 2 + first_hold:]
    assert len(held) > 0.5 * RATE_HZ and np.ptp(held, axis=0).max() < 1e-9
    assert np.allclose(servo.generator.qd, 0.0, atol=1e-9)


def test_statuses_are_documented_and_rejections_typed(kin):
    _, _, statuses, verdicts, _ = _run_stream(kin, 4)
    assert set(statuses) <= set(STATUSES)
    expected = {'nan': STATUS_INVALID_INPUT, 'frame': STATUS_INVALID_INPUT,
                'outside': STATUS_OUT_OF_WORKSPACE}
    box_min, box_max = np.array(ServoConfig.workspace_min), np.array(ServoConfig.workspace_max)
    for kind, p, verdict in verdicts:
        assert verdict.status in STATUSES
        if kind in expected:
            assert not verdict.accepted and verdict.status == expected[kind] and verdict.message
        elif np.all(p >= box_min) and np.all(p <= box_max):
            assert verdict.accepted and verdict.status not in REJECTED
        else:  # a random nearby configuration can put the tcp above the box
            assert not verdict.accepted and verdict.status == STATUS_OUT_OF_WORKSPACE
    assert any(v.status == STATUS_UNREACHABLE for k, _, v in verdicts if k == 'far')


def test_rejected_target_keeps_previous_goal(kin):
    servo = ArmServo(ServoConfig(rate_hz=RATE_HZ), kin)
    servo.reset(robot.HOME_Q)
    goal = servo.q_goal.copy()
    assert servo.set_target([np.inf, 0, 0], [0, 0, 0, 1], 0.0).status == STATUS_INVALID_INPUT
    assert servo.set_target([0.3, 0, 0.2], [0, 0, 0, 0], 0.0).status == STATUS_INVALID_INPUT
    assert servo.set_target([0.3, 0, 0.2, 0, 0], None, 0.0).status == STATUS_INVALID_INPUT
    assert servo.set_target([0.9, 0, 0.2], [0, 0, 0, 1], 0.0).status == STATUS_OUT_OF_WORKSPACE
    np.testing.assert_array_equal(servo.q_goal, goal)
    cmd = servo.update(0.01)
    assert cmd.status == STATUS_OUT_OF_WORKSPACE
    np.testing.assert_allclose(cmd.q, robot.HOME_Q)


def test_pose7_form_and_tracking_converges(kin):
    servo = ArmServo(ServoConfig(rate_hz=240.0), kin)
    servo.reset(robot.HOME_Q)
    q_goal = robot.HOME_Q + np.array([0.2, 0.1, -0.1, 0.1, -0.1, 0.2])
    pose7 = kin.fk(q_goal).as_vector()
    for k in range(480):
        now = k / 240.0
        if k % 8 == 0:
            assert servo.set_target(pose7, stamp_s=now).accepted
        cmd = servo.update(now)
    assert np.linalg.norm(kin.fk(cmd.q).position - pose7[:3]) < 1e-4
    assert cmd.status == 'ok'


def test_clamp_gripper():
    assert clamp_gripper(-0.01) == 0.0
    assert clamp_gripper(0.5) == pytest.approx(0.08)
    assert clamp_gripper(0.03) == pytest.approx(0.03)
    with pytest.raises(ValueError):
        clamp_gripper(float('nan'))
