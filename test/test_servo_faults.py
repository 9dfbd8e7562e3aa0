"""ArmServo under hostile targets and measured joints (issue 11, items 1-3): no crash, no jump."""
import numpy as np
import pytest
from sensor_msgs.msg import JointState

from rev_msgs_py.errors import MessageError, OutOfRangeError
from rev_msgs_py.geometry import normalise_quaternion
from rev_msgs_py.joint_state import joint_positions
from rev_ros.arm import robot
from rev_ros.arm.gripper import GripperRamp
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.arm.motion import load_motion_limits
from rev_ros.arm.servo import (STATUS_HOLDING, STATUS_INVALID_INPUT, STATUS_OUT_OF_WORKSPACE, STATUS_RESYNCING,
                               ArmServo, ServoConfig)

RATE_HZ = 200.0
DT = 1.0 / RATE_HZ
REL_TOL = 0.02
OVERFLOWING_QUATERNIONS = ([1e200, 1e200, 1e200, 1e200], [1e160, 0.0, 0.0, 1.0], [0.0, -1e155, 0.0, 0.0])


@pytest.fixture(scope='module')
def kin():
    return PiperKinematics()


def _started_servo(kin, q=robot.HOME_Q):
    """A servo started by consistent measured joints at q (the gate's start-up confirmation)."""
    servo = ArmServo(ServoConfig(rate_hz=RATE_HZ), kin)
    k = 0
    while not servo.started:
        servo.observe_joints(q, k * DT)
        k += 1
        assert k < 50
    return servo, k * DT


def assert_within_limits(qs, lower, upper):
    """Positions, and velocity / acceleration / jerk by finite differences at the command rate."""
    limits = load_motion_limits()
    qs = np.asarray(qs)
    assert np.all(np.isfinite(qs))
    assert np.all(qs >= lower - 1e-9) and np.all(qs <= upper + 1e-9)
    vel = np.diff(qs, axis=0) / DT
    acc = np.diff(vel, axis=0) / DT
    jerk = np.diff(acc, axis=0) / DT
    for name, values, bound in (('velocity', vel, limits.max_velocity),
                                ('acceleration', acc, limits.max_acceleration),
                                ('jerk', jerk, limits.max_jerk)):
        peak = np.abs(values).max(axis=0)
        assert np.all(peak <= np.asarray(bound) * (1 + REL_TOL) + 1e-6), f'{name} {peak} > {bound}'


@pytest.mark.parametrize('quat', OVERFLOWING_QUATERNIONS)
def test_overflowing_quaternion_is_rejected_not_fatal(kin, quat):
    servo, now = _started_servo(kin)
    goal = servo.q_goal.copy()
    verdict = servo.set_target([0.3, 0.0, 0.2], quat, now)
    assert not verdict.accepted and verdict.status == STATUS_INVALID_INPUT
    assert 'quaternion norm' in verdict.message
    np.testing.assert_array_equal(servo.q_goal, goal)
    assert np.all(np.isfinite(servo.update(now + DT).q))


@pytest.mark.parametrize('quat', OVERFLOWING_QUATERNIONS)
def test_wire_layer_rejects_overflowing_quaternion(quat):
    with pytest.raises(OutOfRangeError):
        normalise_quaternion(quat)


def test_wire_layer_rejects_huge_joint_values():
    msg = JointState(name=list(robot.ARM_JOINTS), position=[1e30] * 6)
    with pytest.raises(OutOfRangeError):
        joint_positions(msg, robot.ARM_JOINTS)


def _hostile_states():
    off = robot.HOME_Q.copy()
    off[0] += 0.5
    yield 'all 1e30', np.full(6, 1e30)
    yield 'joint1 -1e30', np.append(-1e30, robot.HOME_Q[1:])
    yield 'NaN', np.full(6, np.nan)
    yield 'beyond the limits', robot.ARM_UPPER + 0.3
    yield 'joint1 off by 0.5 rad', off


def test_bogus_joint_states_while_holding_never_move_the_command(kin):
    servo, now = _started_servo(kin)
    qs = []
    for k in range(400):
        t = now + k * DT
        if k % 2:
            for _name, q in _hostile_states():
                assert not servo.observe_joints(q, t).accepted
        else:
            assert servo.observe_joints(robot.HOME_Q, t).accepted  # the real arm, at 200 Hz
        qs.append(servo.update(t).q)
    np.testing.assert_allclose(qs, np.tile(robot.HOME_Q, (len(qs), 1)), atol=1e-12)


def test_a_starved_receiver_does_not_open_the_gate(kin):
    """After a 1 s gap in the stream (a node starved of the CPU), one state 0.5 rad away is still
    rejected: the speed bound's time allowance is capped. A real arm that did move there is taken
    once it is confirmed by agreeing states."""
    from rev_ros.arm.joint_gate import JointStateGate
    gate = JointStateGate(kin.lower, kin.upper, robot.ARM_MAX_VELOCITY)
    for k in range(10):
        gate.check(robot.HOME_Q, k * DT)
    assert gate.q_ref is not None
    t = 10 * DT + 1.0
    off = robot.HOME_Q + np.array([0.5, 0, 0, 0, 0, 0])
    assert not gate.check(off, t).accepted
    assert gate.check(robot.HOME_Q + 0.1, t + DT).accepted  # within the capped allowance
    verdicts = [gate.check(off, t + (2 + k) * DT) for k in range(5)]
    assert [v.accepted for v in verdicts] == [False] * 4 + [True] and verdicts[-1].jumped


def test_confirmed_jump_ramps_within_limits(kin):
    """A simulator reset teleports the arm: the command ramps there, it does not jump."""
    start = robot.HOME_Q + np.array([0.6, -0.3, 0.4, 0.5, -0.4, 0.8])
    servo, now = _started_servo(kin, start)
    qs, statuses = [servo.update(now).q], []
    for k in range(1, int(3.0 * RATE_HZ)):
        t = now + k * DT
        servo.observe_joints(robot.HOME_Q, t)  # the arm now reads home, persistently
        cmd = servo.update(t)
        qs.append(cmd.q)
        statuses.append(cmd.status)
    assert_within_limits(qs, kin.lower, kin.upper)
    assert STATUS_RESYNCING in statuses
    np.testing.assert_allclose(qs[-1], robot.HOME_Q, atol=1e-6)
    assert statuses[-1] == STATUS_HOLDING


def test_resync_ramps_from_the_moving_command(kin):
    """A discontinuity while braking: the ramp starts from the commanded state, not from rest."""
    servo, now = _started_servo(kin)
    target = kin.fk(robot.HOME_Q + 0.4)
    qs = []
    for k in range(int(2.5 * RATE_HZ)):
        t = now + k * DT
        if k < 60:
            servo.set_target(target.position, target.quaternion_xyzw, t)
        if k > 80:
            servo.observe_joints(robot.HOME_Q - 0.3, t)
        qs.append(servo.update(t).q)
    assert_within_limits(qs, kin.lower, kin.upper)
    np.testing.assert_allclose(qs[-1], robot.HOME_Q - 0.3, atol=1e-6)


def test_gripper_ramp_is_rate_limited_after_every_discontinuity():
    ramp = GripperRamp(DT)
    ramp.reset(0.0)
    openings = []
    for k in range(600):
        if k in (0, 150, 160, 400):
            ramp.set_goal([0.08, 0.0, 1e9, -5.0][[0, 150, 160, 400].index(k)])
        if k == 300:
            ramp.reset(0.08)  # measured opening jumped (e.g. simulator reset): start there
        openings.append(ramp.update())
    steps = np.abs(np.diff(openings))
    steps = np.delete(steps, 299)  # the reset itself is a new start, not a command step
    assert steps.max() <= robot.GRIPPER_MAX_SPEED_M_S * DT * (1 + 1e-9)
    assert min(openings) >= 0.0 and max(openings) <= robot.GRIPPER_MAX_M
    step = robot.GRIPPER_MAX_SPEED_M_S * DT
    assert openings[149] == pytest.approx(150 * step)  # 0 -> 0.08 m takes 0.8 s, not one cycle
    assert openings[-1] == pytest.approx(0.0)


def test_gripper_hold_stops_the_ramp_where_it_is_until_released_or_a_new_goal():
    """ik_node holds the gripper while its target streamer is gone (a killed policy_node must not
    go on closing the fingers on an object and push the arm after it is at rest)."""
    ramp = GripperRamp(DT)
    ramp.reset(0.08)
    ramp.set_goal(0.0)
    for _ in range(50):
        ramp.update()
    halfway = ramp.opening
    assert 0.0 < halfway < 0.08
    ramp.hold(True)
    assert [ramp.update() for _ in range(100)] == [halfway] * 100
    ramp.hold(False)  # targets resumed: on towards the goal kept
    assert ramp.update() == pytest.approx(halfway - robot.GRIPPER_MAX_SPEED_M_S * DT)
    ramp.hold(True)
    ramp.set_goal(0.08)  # a new gripper command is a new intent: it moves again
    assert ramp.update() > halfway - robot.GRIPPER_MAX_SPEED_M_S * DT


def test_gripper_speed_matches_the_urdf_fingers():
    import xml.etree.ElementTree as ET
    root = ET.parse(robot.urdf_path()).getroot()
    speeds = [float(j.find('limit').get('velocity')) for j in root.iter('joint')
              if j.get('name') in robot.FINGER_JOINTS]
    assert len(speeds) == 2
    assert robot.GRIPPER_MAX_SPEED_M_S == pytest.approx(sum(speeds))


def test_message_errors_are_value_errors():
    assert issubclass(OutOfRangeError, MessageError)


def test_a_lost_target_publisher_brakes_at_once_and_a_new_target_resumes(kin):
    """source_lost (ik_node's DDS liveliness watch) brakes within the limits long before the
    stale timeout, says why while braking and holding, and the next accepted target clears it."""
    from rev_ros.arm.servo import STATUS_OK, STATUS_STALE_STOPPING
    servo, t = _started_servo(kin)
    servo.cfg = ServoConfig(rate_hz=RATE_HZ, target_timeout_s=5.0)  # the timeout alone would wait 5 s
    start = kin.fk(robot.HOME_Q).position
    quat = kin.fk(robot.HOME_Q).quaternion_xyzw
    qs = []
    for k in range(120):  # a fast move: 20 cm in 0.6 s, targets every cycle
        p = start + np.array([0.0, 0.2, 0.0]) * min(1.0, k / 120)
        assert servo.set_target(p, quat, t).accepted
        cmd = servo.update(t)
        qs.append(cmd.q)
        qs_were_lost = cmd.source_lost
        t += DT
    assert np.max(np.abs(servo.generator.qd)) > 0.1
    servo.source_lost('target publisher gone (test)')
    statuses = []
    for _ in range(200):  # 1 s, no target
        cmd = servo.update(t)
        qs.append(cmd.q)
        statuses.append((cmd.status, cmd.status_message))
        t += DT
        if servo.generator.at_rest:
            break
    assert servo.generator.at_rest and len(statuses) < 100, 'braked within 0.5 s, not after the 5 s timeout'
    assert statuses[0][0] == STATUS_STALE_STOPPING and 'target publisher gone (test)' in statuses[0][1]
    assert_within_limits(np.array(qs), kin.lower, kin.upper)
    held = servo.update(t)
    assert held.status == STATUS_HOLDING and "target publisher gone" in held.status_message
    assert held.source_lost and not qs_were_lost
    assert servo.set_target(start, quat, t).accepted
    resumed = servo.update(t + DT)
    assert resumed.status == STATUS_OK and not resumed.source_lost


def test_states_resuming_after_a_gap_a_little_off_the_command_resync(kin):
    """A simulator restarted under a moving command holds the arm at its start pose until the
    command comes within reset_capture_rad (0.05 rad) of it; a real arm would leap to it. States
    that resume 0.07 rad off the command (under resync_threshold_rad, 0.1) must still make the
    command ramp there; before, the servo went on commanding the old path."""
    servo, now = _started_servo(kin)
    off = robot.HOME_Q + np.array([0.07, 0, 0, 0, 0, 0])
    target = kin.fk(off)
    t = now
    for _ in range(int(1.5 * RATE_HZ)):  # the simulator is dead: no joint states, the targets go on
        t += DT
        servo.set_target(target.position, target.quaternion_xyzw, t)
        servo.update(t)
    assert np.max(np.abs(servo.generator.q - robot.HOME_Q)) > 0.06
    statuses, qs = [], []
    for _ in range(int(2.0 * RATE_HZ)):  # restarted: it reads home and holds there
        t += DT
        servo.observe_joints(robot.HOME_Q, t)
        servo.set_target(target.position, target.quaternion_xyzw, t)
        cmd = servo.update(t)
        statuses.append(cmd.status)
        qs.append(cmd.q)
    assert STATUS_RESYNCING in statuses
    assert min(np.max(np.abs(q - robot.HOME_Q)) for q in qs) < 0.05  # the simulator captures it
    assert_within_limits(qs, kin.lower, kin.upper)


def test_a_resync_ramp_braked_halfway_is_resumed_not_left_pending(kin):
    """The generator brakes instead of following its goal when Ruckig fails on a cycle
    (MotionGenerator.update: stop()). A resync ramp cut short like that used to leave the servo
    'resyncing' for good, at rest short of the measured joints, deferring every target. It must
    ramp on from rest and then take targets again."""
    start = robot.HOME_Q + np.array([0.6, -0.3, 0.4, 0.5, -0.4, 0.8])
    servo, now = _started_servo(kin, start)
    target = kin.fk(robot.HOME_Q + 0.05)
    qs, statuses = [], []
    for k in range(int(4.0 * RATE_HZ)):
        t = now + k * DT
        servo.observe_joints(robot.HOME_Q, t)  # the arm now reads home, persistently
        if k == 60:
            assert servo.resyncing and not servo.generator.at_rest
            servo.generator.stop()  # what a failed Ruckig cycle does
        if k >= 600:
            servo.set_target(target.position, target.quaternion_xyzw, t)
        cmd = servo.update(t)
        qs.append(cmd.q)
        statuses.append(cmd.status)
    assert_within_limits(qs, kin.lower, kin.upper)
    assert min(np.max(np.abs(q - robot.HOME_Q)) for q in qs[:600]) < 1e-6  # the ramp got there
    assert statuses[-1] != STATUS_RESYNCING
    np.testing.assert_allclose(qs[-1], robot.HOME_Q + 0.05, atol=1e-3)  # and the targets drive it again


def test_an_arm_that_stands_still_away_from_the_command_is_ramped_to(kin):
    """The driver takes no commands (the arm stands at home) while the targets move the command
    away: after 1 s the command ramps back to the arm within the limits; targets then drive it
    again (and, the arm still refusing, it ramps back again). The arm never has a command more
    than the 1 s of travel away from it."""
    servo, now = _started_servo(kin)
    qs, statuses, offs = [], [], []
    for k in range(int(5.0 * RATE_HZ)):
        t = now + k * DT
        target = kin.fk(robot.HOME_Q + 0.3 * np.sin(0.5 * t) * np.array([1, 0.5, -0.5, 0, 0.5, 0]))
        servo.set_target(target.position, target.quaternion_xyzw, t)
        servo.observe_joints(robot.HOME_Q, t)
        cmd = servo.update(t)
        qs.append(cmd.q)
        statuses.append(cmd.status)
        offs.append(np.max(np.abs(cmd.q - robot.HOME_Q)))
    assert_within_limits(qs, kin.lower, kin.upper)
    assert STATUS_RESYNCING in statuses
    first = statuses.index(STATUS_RESYNCING)
    assert 1.6 <= first * DT < 2.2  # the command is 0.1 rad off after about 0.7 s, then 1 s of standing still
    assert 'stood still' in servo._resync_message
    assert min(offs[first:first + int(1.0 * RATE_HZ)]) < 1e-6  # back at the arm
    assert max(offs) < 0.3


def test_a_lagging_arm_that_moves_is_not_resynced(kin):
    """Measured joints 0.15 rad behind a moving command, but moving: the arm follows, no ramp."""
    servo, now = _started_servo(kin)
    statuses = []
    for k in range(int(4.0 * RATE_HZ)):
        t = now + k * DT
        target = kin.fk(robot.HOME_Q + np.array([0.4 * np.sin(t), 0, 0, 0, 0, 0]))
        servo.set_target(target.position, target.quaternion_xyzw, t)
        cmd = servo.update(t)
        lagging = cmd.q.copy()
        lagging[0] -= 0.15 * np.sign(cmd.qd[0]) if abs(cmd.qd[0]) > 1e-3 else 0.0
        servo.observe_joints(lagging, t)
        statuses.append(cmd.status)
    assert STATUS_RESYNCING not in statuses


def test_a_target_outside_the_workspace_is_rejected_as_such_while_resyncing(kin):
    servo, now = _started_servo(kin)
    servo.resync(robot.HOME_Q + 0.2, 'test')
    verdict = servo.set_target([0.9, 0.0, 0.2], [0, 0, 0, 1], now)
    assert not verdict.accepted and verdict.status == STATUS_OUT_OF_WORKSPACE
    inside = kin.fk(robot.HOME_Q)
    assert servo.set_target(inside.position, inside.quaternion_xyzw, now).status == STATUS_RESYNCING
