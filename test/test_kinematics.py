"""Forward kinematics and Jacobians of rev_ros.arm.kinematics against independent references.

(a) link6 poses from the vendor description, (b) PyBullet on our URDF, (c) finite differences.
"""
import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest

from rev_ros.arm import robot
from rev_ros.arm.kinematics import PiperKinematics

# Vendor reference (a): computed once with test/helpers/vendor_fk_reference.py, which chains the
# joint1..joint6 origins (xyz, rpy) and axes of the vendor file
# /work/shared/reference/piper/piper_description.urdf with plain numpy (not our URDF, not
# Pinocchio). Rerun that script to regenerate; the vendor file is not needed at test time.
VENDOR_LINK6 = [  # (q rad, link6 position m in base_link, link6 rotation matrix)
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
     [0.055301803014, 0.001416380326, 0.195472792085],
     [[0.000006962186, 0.000016000049, 0.999999999848],
      [0.999999999951, 0.000007007459, -0.000006962298],
      [-0.000007007570, 0.999999999847, -0.000016000000]]),
    ([0.0, 1.2, -1.2, 0.0, 1.1, 0.0],
     [0.213172085177, 0.001415906852, 0.360364267516],
     [[0.000003688638, 0.891214617494, 0.453581862018],
      [0.999999999981, -0.000001019254, -0.000006129575],
      [-0.000005000452, 0.453581862032, -0.891214617480]]),
    ([0.5, 0.8, -0.6, 0.3, -0.4, 1.0],
     [0.139014007708, 0.086913208179, 0.356489743524],
     [[0.000439309499, -0.579250883328, 0.815149201785],
      [0.318788818497, 0.772700607845, 0.548914801985],
      [-0.947825667625, 0.259619307449, 0.184998159426]]),
    ([-1.0, 2.0, -2.0, -1.2, 0.9, -1.5],
     [0.300014762843, -0.335297767253, 0.390924085277],
     [[0.026095053352, -0.259841675033, 0.965298581842],
      [-0.941281048044, -0.331541288405, -0.063799394003],
      [0.336614076923, -0.906952412202, -0.253235631810]]),
    ([2.0, 0.3, -2.5, 1.5, -1.1, 2.0],
     [0.128961620686, -0.467069201271, 0.442592078982],
     [[0.793886355063, -0.051679105745, -0.605866095168],
      [-0.509778725061, 0.486577982159, -0.709483980617],
      [0.331466599705, 0.872107296900, 0.359942712071]]),
    ([-2.5, 2.9, -0.2, -0.7, 0.2, -0.3],
     [0.017019184045, -0.009370793309, -0.010329659355],
     [[0.049553949156, -0.507566098002, 0.860186643864],
      [-0.647130228952, 0.639696139983, 0.414742468609],
      [-0.760767292212, -0.577204906987, -0.296761895212]]),
]


@pytest.fixture(scope='module')
def kin():
    return PiperKinematics()


@pytest.fixture(scope='module')
def bullet():
    """(client id, {joint name: index}, tcp link index) of our URDF in a DIRECT PyBullet client."""
    client = pb.connect(pb.DIRECT)
    body = pb.loadURDF(str(robot.urdf_path()), useFixedBase=True, physicsClientId=client)
    joints, tcp = {}, None
    for i in range(pb.getNumJoints(body, physicsClientId=client)):
        info = pb.getJointInfo(body, i, physicsClientId=client)
        joints[info[1].decode()] = i
        if info[12].decode() == robot.TCP_FRAME:
            tcp = i
    assert tcp is not None, 'tcp link not found in PyBullet'
    yield client, body, joints, tcp
    pb.disconnect(client)


def random_configs(kin, n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(kin.lower, kin.upper, size=(n, kin.nq))


@pytest.mark.parametrize('q, position, rotation', VENDOR_LINK6)
def test_link6_matches_vendor_chain(kin, q, position, rotation):
    pose = kin.frame_pose(q, robot.FLANGE_FRAME)
    np.testing.assert_allclose(pose.position, position, atol=1e-6, rtol=0)
    np.testing.assert_allclose(pose.rotation, rotation, atol=1e-6, rtol=0)


def test_tcp_is_0p11_m_along_link6_z(kin):
    for q in random_configs(kin, 5, seed=3):
        flange, tcp = kin.frame_pose(q, robot.FLANGE_FRAME), kin.fk(q)
        np.testing.assert_allclose(tcp.position, flange.position + 0.11 * flange.rotation[:, 2], atol=1e-12)
        np.testing.assert_allclose(tcp.rotation, flange.rotation, atol=1e-12)


def test_tcp_matches_pybullet(kin, bullet):
    client, body, joints, tcp = bullet
    for q in random_configs(kin, 50, seed=1):
        for name, value in zip(robot.ARM_JOINTS, q):
            pb.resetJointState(body, joints[name], value, physicsClientId=client)
        for name in robot.FINGER_JOINTS:
            pb.resetJointState(body, joints[name], 0.0, physicsClientId=client)
        state = pb.getLinkState(body, tcp, computeForwardKinematics=True, physicsClientId=client)
        position, quat_xyzw = np.array(state[4]), np.array(state[5])  # URDF link frame
        rotation = np.array(pb.getMatrixFromQuaternion(quat_xyzw)).reshape(3, 3)
        pose = kin.fk(q)
        np.testing.assert_allclose(pose.position, position, atol=1e-4, rtol=0)
        np.testing.assert_allclose(pose.rotation, rotation, atol=1e-4, rtol=0)


@pytest.mark.parametrize('frame', [robot.TCP_FRAME, robot.FLANGE_FRAME])
def test_jacobian_matches_finite_differences(kin, frame):
    h = 1e-6
    for q in random_configs(kin, 5, seed=2):
        J = kin.jacobian(q, frame)
        assert J.shape == (6, 6)
        numeric = np.zeros((6, 6))
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = h
            plus, minus = kin.frame_pose(q + dq, frame), kin.frame_pose(q - dq, frame)
            numeric[:3, j] = (plus.position - minus.position) / (2 * h)
            numeric[3:, j] = pin.log3(plus.rotation @ minus.rotation.T) / (2 * h)  # world-aligned omega
        np.testing.assert_allclose(J, numeric, atol=1e-6, rtol=0)


def test_fk_changes_with_each_joint(kin):
    """Each joint moves the tcp (guards against a joint silently locked or dropped)."""
    q0 = robot.HOME_Q
    base = kin.fk(q0)
    for j in range(6):
        q = q0.copy()
        q[j] += 0.1
        moved = kin.fk(q)
        change = np.linalg.norm(moved.position - base.position) + np.linalg.norm(moved.rotation - base.rotation)
        assert change > 1e-3, f'joint{j + 1} has no effect on the tcp'
