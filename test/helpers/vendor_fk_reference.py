"""Reference FK of link6 from the vendor's PiPER description, with plain numpy.

Run once by a developer (not at test time; the vendor file is absent on user machines):

    python test/helpers/vendor_fk_reference.py /work/shared/reference/piper/piper_description.urdf

It chains the vendor joint origins (xyz, rpy) and axes of joint1..joint6 from base_link to
link6, T = prod_j origin_j * rot(axis_j, q_j), and prints the configurations with the resulting
link6 positions (m) and rotation matrices as Python literals for test/test_kinematics.py.
"""
import sys
import xml.etree.ElementTree as ET

import numpy as np

ARM_JOINTS = ('joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6')
CONFIGS = [
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 1.2, -1.2, 0.0, 1.1, 0.0],
    [0.5, 0.8, -0.6, 0.3, -0.4, 1.0],
    [-1.0, 2.0, -2.0, -1.2, 0.9, -1.5],
    [2.0, 0.3, -2.5, 1.5, -1.1, 2.0],
    [-2.5, 2.9, -0.2, -0.7, 0.2, -0.3],
]


def rotation_about(axis, angle):
    """Rodrigues rotation (3, 3) about a unit axis (3,) by angle rad."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def rpy_matrix(roll, pitch, yaw):
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return rotation_about([0, 0, 1], yaw) @ rotation_about([0, 1, 0], pitch) @ rotation_about([1, 0, 0], roll)


def homogeneous(R, t):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def read_joints(urdf_path):
    """{name: (origin 4x4, axis (3,))} of the arm joints."""
    root = ET.parse(urdf_path).getroot()
    joints = {}
    for joint in root.findall('joint'):
        name = joint.get('name')
        if name not in ARM_JOINTS:
            continue
        origin = joint.find('origin')
        xyz = [float(v) for v in origin.get('xyz', '0 0 0').split()]
        rpy = [float(v) for v in origin.get('rpy', '0 0 0').split()]
        axis = [float(v) for v in joint.find('axis').get('xyz').split()]
        joints[name] = (homogeneous(rpy_matrix(*rpy), xyz), np.array(axis))
    return joints


def link6_pose(joints, q):
    T = np.eye(4)
    for name, angle in zip(ARM_JOINTS, q):
        origin, axis = joints[name]
        T = T @ origin @ homogeneous(rotation_about(axis, angle), np.zeros(3))
    return T


def main(urdf_path):
    joints = read_joints(urdf_path)
    np.set_printoptions(precision=12, floatmode='fixed')
    print('VENDOR_LINK6 = [  # (q rad, link6 position m, link6 rotation)')
    for q in CONFIGS:
        T = link6_pose(joints, q)
        pos = ', '.join(f'{v:.12f}' for v in T[:3, 3])
        rot = ',\n      '.join('[' + ', '.join(f'{v:.12f}' for v in row) + ']' for row in T[:3, :3])
        print(f'    ({q},\n     [{pos}],\n     [{rot}]),')
    print(']')


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else '/work/shared/reference/piper/piper_description.urdf')
