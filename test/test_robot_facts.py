"""rev_ros/arm/robot.py agrees with config/robots/piper.urdf (via Pinocchio); config/piper.yaml is
generated from it (test_config_dump.py)."""
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from rev_ros.arm import robot
from rev_ros.arm.kinematics import PiperKinematics

# Vendor position limits of joint1..joint6 (reference/piper/FACTS.md); ours may only be tighter.
VENDOR_LOWER = np.array([-2.618, 0.0, -2.967, -1.832, -1.22, -3.14])
VENDOR_UPPER = np.array([2.618, 3.14, 0.0, 1.832, 1.22, 3.14])


@pytest.fixture(scope='module')
def full_model():
    return pin.buildModelFromUrdf(str(robot.urdf_path()))


def test_helpers_name_the_module_constants():
    assert robot.base_link_name() == robot.BASE_FRAME and robot.end_effector_name() == robot.TCP_FRAME
    assert robot.joint_names() == list(robot.ARM_JOINTS) and robot.urdf_path().is_file()


def test_arm_limits_match_urdf():
    kin = PiperKinematics()
    np.testing.assert_allclose(kin.lower, robot.ARM_LOWER, atol=1e-12)
    np.testing.assert_allclose(kin.upper, robot.ARM_UPPER, atol=1e-12)
    np.testing.assert_allclose(kin.max_velocity, robot.ARM_MAX_VELOCITY, atol=1e-12)
    assert np.all(robot.ARM_LOWER < robot.ARM_UPPER)
    assert kin.within_limits(robot.HOME_Q)


def test_arm_limits_within_vendor_limits():
    assert np.all(robot.ARM_LOWER >= VENDOR_LOWER - 1e-9)
    assert np.all(robot.ARM_UPPER <= VENDOR_UPPER + 1e-9)


def test_every_joint_has_a_velocity_limit(full_model):
    assert full_model.nq == 8  # 6 arm joints + 2 fingers
    for i in range(1, full_model.njoints):
        joint = full_model.joints[i]
        limit = full_model.velocityLimit[joint.idx_v]
        assert limit > 0, f'{full_model.names[i]} has velocity limit {limit}'


def test_fingers_open_to_gripper_range(full_model):
    total = 0.0
    for name in robot.FINGER_JOINTS:
        idx = full_model.joints[full_model.getJointId(name)].idx_q
        assert full_model.lowerPositionLimit[idx] == 0.0
        total += full_model.upperPositionLimit[idx]
    assert total == pytest.approx(robot.GRIPPER_MAX_M)
    assert robot.finger_positions(0.06) == pytest.approx((0.03, 0.03))
    assert robot.finger_positions(1.0) == pytest.approx((0.04, 0.04))  # clipped to the range
    assert robot.finger_positions(-1.0) == (0.0, 0.0)


def test_every_link_has_an_inertia():
    root = ET.parse(robot.urdf_path()).getroot()
    links = root.findall('link')
    assert {link.get('name') for link in links} >= {robot.BASE_FRAME, robot.TCP_FRAME, robot.FLANGE_FRAME}
    for link in links:
        name = link.get('name')
        inertial = link.find('inertial')
        assert inertial is not None, f'link {name} has no <inertial>'
        assert float(inertial.find('mass').get('value')) > 0, f'link {name} has no mass'
        i = {k: float(v) for k, v in inertial.find('inertia').attrib.items()}
        tensor = np.array([[i['ixx'], i['ixy'], i['ixz']], [i['ixy'], i['iyy'], i['iyz']],
                           [i['ixz'], i['iyz'], i['izz']]])
        assert np.all(np.linalg.eigvalsh(tensor) > 0), f'link {name} inertia is not positive definite'


def test_pinocchio_bodies_have_mass(full_model):
    for i in range(1, full_model.njoints):
        assert full_model.inertias[i].mass > 0, f'body of {full_model.names[i]} has no mass'
    for frame in (robot.BASE_FRAME, robot.FLANGE_FRAME, robot.TCP_FRAME):
        assert full_model.existFrame(frame), f'frame {frame} missing from the URDF'
