"""ros2 launch rev_ros rev.launch.py [task:=pick_place] [seed:=1000] [checkpoint:=DIR] [sim:=true]

The closed loop on a full ROS 2 Jazzy install: sim_bridge_node (or the real arm's
piper_ctrl_single_node when sim:=false), ik_node and policy_node, each with its YAML in
share/rev_ros/config/nodes/. Publish a geometry_msgs/PointStamped on /referring_point (or use
RViz's Publish Point tool with /clicked_point remapped) to steer the policy.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory('rev_ros')
    params = os.path.join(share, 'config', 'nodes')
    task, seed, checkpoint, sim = (LaunchConfiguration(n) for n in ('task', 'seed', 'checkpoint', 'sim'))
    return LaunchDescription([
        DeclareLaunchArgument('task', default_value='pick_place'),
        DeclareLaunchArgument('seed', default_value='1000'),
        DeclareLaunchArgument('checkpoint', default_value=os.path.join(share, 'checkpoints', 'pick_place')),
        DeclareLaunchArgument('sim', default_value='true', description='start the PyBullet bridge'),
        Node(package='rev_ros', executable='sim_bridge_node', name='sim_bridge_node', condition=IfCondition(sim),
             parameters=[os.path.join(params, 'sim_bridge.yaml'), {'task': task, 'seed': seed}]),
        Node(package='rev_ros', executable='ik_node', name='ik_node',
             parameters=[os.path.join(params, 'ik_node.yaml')]),
        Node(package='rev_ros', executable='policy_node', name='policy_node',
             parameters=[os.path.join(params, 'policy_node.yaml'), {'checkpoint': checkpoint}]),
    ])
