"""ros2 launch rev_ros rev.launch.py [task:=pick_place] [seed:=1000] [checkpoint:=DIR] [sim:=true]
                                   [namespace:=NS] [rviz:=false] [sim_params:=YAML] [ik_params:=YAML]
                                   [policy_params:=YAML]

The closed loop on a full ROS 2 Jazzy install: sim_bridge_node (or, with sim:=false, the real
arm's piper_ctrl_single_node started by you), ik_node and policy_node, each with its YAML from
share/rev_ros/config/nodes/ (or the file you pass), all under `namespace` (so two stacks can run
side by side). `task` picks the task of the simulated scene and that task's bundled checkpoint
unless `checkpoint` names another. Steer with a geometry_msgs/PointStamped on `referring_point`,
or RViz's Publish Point tool with the shipped config (rviz:=true).

`ros2 launch` needs a full ROS install (launch_ros depends on composition_interfaces, which has no
PyPI wheel); on a PyPI-only install `rev demo` starts the same three nodes.
"""
import os

# name -> (default, description); a default of None is resolved from the share directory.
ARGUMENTS = {
    'task': ('pick_place', 'task of the scene and of the bundled checkpoint: pick_place, lift, push'),
    'seed': ('1000', 'scene seed of the simulated task'),
    'checkpoint': ('', 'checkpoint directory (empty: the bundled checkpoints/<task>)'),
    'sim': ('true', 'start the PyBullet bridge (false: the real arm driver is running)'),
    'namespace': ('', 'namespace of the whole stack, e.g. left'),
    'rviz': ('false', 'start rviz2 with config/rviz/rev.rviz'),
    'sim_params': (None, 'parameter file of sim_bridge_node'),
    'ik_params': (None, 'parameter file of ik_node'),
    'policy_params': (None, 'parameter file of policy_node'),
}


def default_value(name: str, share: str) -> str:
    """Default of a launch argument; parameter files default to share/config/nodes/<node>.yaml."""
    files = {'sim_params': 'sim_bridge.yaml', 'ik_params': 'ik_node.yaml', 'policy_params': 'policy_node.yaml'}
    default = ARGUMENTS[name][0]
    return os.path.join(share, 'config', 'nodes', files[name]) if default is None else default


def checkpoint_for(values: dict, share: str) -> str:
    """The policy's checkpoint: the one given, else the bundled one of the chosen task."""
    return values['checkpoint'] or os.path.join(share, 'checkpoints', values['task'])


def node_specs(values: dict, share: str) -> list:
    """The nodes to start for resolved argument `values` ({name: str}): a list of dicts with
    executable, namespace and parameters (files and overrides), in start order."""
    ns = values['namespace'].strip('/')
    specs = []
    if values['sim'].lower() == 'true':
        specs.append({'executable': 'sim_bridge_node', 'namespace': ns,
                      'parameters': [values['sim_params'], {'task': values['task'], 'seed': int(values['seed'])}]})
    specs.append({'executable': 'ik_node', 'namespace': ns, 'parameters': [values['ik_params']]})
    specs.append({'executable': 'policy_node', 'namespace': ns,
                  'parameters': [values['policy_params'], {'checkpoint': checkpoint_for(values, share)}]})
    return specs


def _setup(context, share):
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node
    values = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    actions = [Node(package='rev_ros', executable=s['executable'], name=s['executable'], namespace=s['namespace'],
                    parameters=s['parameters'], output='screen') for s in node_specs(values, share)]
    if values['rviz'].lower() == 'true':
        actions.append(Node(package='rviz2', executable='rviz2', namespace=values['namespace'].strip('/'),
                            arguments=['-d', os.path.join(share, 'config', 'rviz', 'rev.rviz')]))
    return actions


def generate_launch_description():
    from ament_index_python.packages import get_package_share_directory
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    share = get_package_share_directory('rev_ros')
    arguments = [DeclareLaunchArgument(name, default_value=default_value(name, share), description=text)
                 for name, (_default, text) in ARGUMENTS.items()]
    return LaunchDescription(arguments + [OpaqueFunction(function=_setup, args=[share])])
