"""ament_python package `rev_ros`: the ReV steerable diffusion policy for the AgileX PiPER.

Builds with `colcon build` on a ROS 2 Jazzy install and with `pip install` on a plain
Python 3.11 machine (rclpy then comes from the ros-jazzy-* wheels on PyPI).
"""
import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'rev_ros'

NODES = {
    'sim_bridge_node': 'sim_bridge.node:main',
    'ik_node': 'rev_ros.nodes.ik_node:main',
    'policy_node': 'rev_ros.nodes.policy_node:main',
    'recorder_node': 'rev_ros.nodes.recorder_node:main',
    'referring_point_publisher': 'rev_ros.nodes.referring_point_publisher:main',
    'robot_state': 'rev_ros.nodes.robot_state:main',
    'image_click_to_point': 'rev_ros.nodes.image_click_to_point:main',
}


def tree(src, dst_root):
    """data_files entries installing every file under `src` below share/rev_ros/`dst_root`."""
    entries = []
    for dirpath, _dirs, files in os.walk(src):
        if files:
            rel = os.path.relpath(dirpath, src)
            dst = os.path.normpath(os.path.join('share', PACKAGE, dst_root, rel))
            entries.append((dst, [os.path.join(dirpath, f) for f in sorted(files)]))
    return entries


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=['rev_core*', 'rev_msgs_py*', 'rev_runtime*', 'rev_ros*', 'sim_bridge*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/launch', glob('launch/*.py')),
    ] + tree('config', 'config') + tree('checkpoints', 'checkpoints'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ReV-ROS developers',
    maintainer_email='rev-ros@example.com',
    description='Steerable diffusion visuomotor policy (ReV) for the AgileX PiPER on ROS 2 Jazzy.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [f'{name} = {target}' for name, target in NODES.items()]
        + ['rev = rev_ros.cli.main:main'],
    },
)
