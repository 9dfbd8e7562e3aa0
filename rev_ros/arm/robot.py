"""AgileX PiPER facts in one place (config/piper.yaml is generated from them by `rev config dump`).

Units: joint angles in rad, gripper opening in m (both fingers together, 0 .. 0.08).
"""
import numpy as np

from rev_msgs_py import topics
from rev_ros.paths import config_path

ARM_JOINTS = ('joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6')
FINGER_JOINTS = ('joint7', 'joint8')
# The vendor driver publishes joint_states_single with 0-based names (joint0..joint6, last = gripper).
DRIVER_JOINT_NAMES = ('joint0', 'joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6')
GRIPPER_JOINT = 'gripper'
BASE_FRAME = topics.BASE_FRAME
TCP_FRAME = topics.TCP_FRAME
FLANGE_FRAME = 'link6'
GRIPPER_MIN_M = 0.0
GRIPPER_MAX_M = 0.08
# Fastest change of the total opening, m/s: both fingers (URDF joint7/joint8 velocity 0.05 m/s).
GRIPPER_MAX_SPEED_M_S = 0.1
# Joint limits (rad): tighter of the vendor URDF and the SDK limits; equal to config/robots/piper.urdf.
ARM_LOWER = np.array([-2.618, 0.0, -2.967, -1.745, -1.22, -2.094])
ARM_UPPER = np.array([2.618, 3.14, 0.0, 1.745, 1.22, 2.094])
ARM_MAX_VELOCITY = np.array([3.14, 3.40, 3.14, 3.92, 3.92, 3.92])
HOME_Q = np.array([0.0, 1.2, -1.2, 0.0, 1.1, 0.0])


def joint_names():
    """The six arm joint names, base to wrist."""
    return list(ARM_JOINTS)


def base_link_name():
    """Frame every Cartesian quantity is expressed in (REP 103: x forward, y left, z up)."""
    return BASE_FRAME


def end_effector_name():
    """The tool centre point frame, centred between the finger pads."""
    return TCP_FRAME


def urdf_path():
    """Path of the project's PiPER description."""
    return config_path('robots', 'piper.urdf')


def finger_positions(opening_m: float):
    """Split a total gripper opening (m) into the two finger joint positions (each 0 .. 0.04 m)."""
    half = 0.5 * float(np.clip(opening_m, GRIPPER_MIN_M, GRIPPER_MAX_M))
    return half, half
