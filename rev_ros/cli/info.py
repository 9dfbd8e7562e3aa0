"""`rev info`: resolved versions of the stack and the PiPER tcp pose at home."""
import importlib.metadata as md

import numpy as np

DISTRIBUTIONS = ('ros-jazzy-rclpy', 'torch', 'pybullet', 'pin', 'ruckig', 'rosbags', 'numpy')


def add_parser(sub):
    """Register `rev info`."""
    p = sub.add_parser('info', help='print resolved versions and the PiPER FK at the home pose')
    p.set_defaults(func=run)


def run(_args) -> int:
    """Print versions and FK; returns 0."""
    from rev_ros.arm import robot
    from rev_ros.arm.kinematics import PiperKinematics
    for dist in DISTRIBUTIONS:
        try:
            print(f'{dist:18s} {md.version(dist)}')
        except md.PackageNotFoundError:
            print(f'{dist:18s} not installed')
    pose = PiperKinematics().fk(robot.HOME_Q)
    np.set_printoptions(precision=4, suppress=True)
    print(f'home q (rad)       {robot.HOME_Q}')
    print(f'tcp position (m)   {pose.position}  in {robot.BASE_FRAME}')
    print(f'tcp quat (xyzw)    {pose.quaternion_xyzw}')
    return 0
