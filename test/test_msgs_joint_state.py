"""JointState lookups by name: order independence and every error path."""
import numpy as np
import pytest
from sensor_msgs.msg import JointState

from rev_msgs_py.errors import JointStateError, NonFiniteError
from rev_msgs_py.joint_state import build_joint_state, joint_positions, joint_velocities

ARM = ['joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6']
Q = np.array([0.1, 1.2, -1.3, 0.4, -0.5, 0.6])


def test_order_independent_lookup():
    shuffled = [5, 2, 0, 4, 1, 3]
    msg = JointState(name=[ARM[i] for i in shuffled] + ['joint7'],
                     position=[float(Q[i]) for i in shuffled] + [0.02],
                     velocity=[float(10 * Q[i]) for i in shuffled] + [0.0])
    np.testing.assert_array_equal(joint_positions(msg, ARM), Q)
    np.testing.assert_array_equal(joint_velocities(msg, ARM), 10 * Q)
    np.testing.assert_array_equal(joint_positions(msg, ['joint7', 'joint1']), [0.02, 0.1])


def test_empty_velocity_gives_zeros():
    msg = build_joint_state(ARM, Q)
    assert len(msg.velocity) == 0
    np.testing.assert_array_equal(joint_velocities(msg, ARM), np.zeros(6))


def test_build_roundtrip_with_stamp():
    msg = build_joint_state(ARM, Q, velocities=-Q, stamp=3.5)
    assert list(msg.name) == ARM and msg.header.stamp.sec == 3 and msg.header.stamp.nanosec == 500_000_000
    np.testing.assert_array_equal(joint_positions(msg, ARM), Q)
    np.testing.assert_array_equal(joint_velocities(msg, ARM), -Q)


def test_missing_names_are_named():
    msg = build_joint_state(ARM[:4], Q[:4])
    with pytest.raises(JointStateError, match=r"\['joint5', 'joint6'\]"):
        joint_positions(msg, ARM)


def test_inconsistent_position_length():
    msg = JointState(name=ARM, position=Q[:5].tolist())
    with pytest.raises(JointStateError, match='6 names but 5 positions'):
        joint_positions(msg, ARM)


@pytest.mark.parametrize('field', ['velocity', 'effort'])
def test_inconsistent_velocity_or_effort_length(field):
    msg = build_joint_state(ARM, Q)
    setattr(msg, field, [0.0, 1.0])
    with pytest.raises(JointStateError, match=f'2 {field} values'):
        joint_positions(msg, ARM)


def test_duplicate_names_are_rejected():
    msg = JointState(name=['joint1', 'joint1'], position=[0.0, 1.0])
    with pytest.raises(JointStateError, match='repeats'):
        joint_positions(msg, ['joint1'])


def test_nan_position_is_rejected():
    q = Q.copy()
    q[2] = np.nan
    with pytest.raises(NonFiniteError, match='position'):
        joint_positions(build_joint_state(ARM, q), ARM)


def test_build_rejects_length_mismatch():
    with pytest.raises(JointStateError, match='5 velocity'):
        build_joint_state(ARM, Q, velocities=Q[:5])
