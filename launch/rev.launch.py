"""ros2 launch rev_ros rev.launch.py [task:=pick_place] [seed:=1000] [checkpoint:=DIR] [sim:=true]
                                   [namespace:=NS] [rviz:=false] [click:=true] [sim_params:=YAML]
                                   [ik_params:=YAML] [policy_params:=YAML] [click_params:=YAML]

The closed loop on a full ROS 2 Jazzy install: sim_bridge_node (or, with sim:=false, the real
arm's piper_ctrl_single_node started by you), ik_node, policy_node and image_click_to_point, each
with its YAML from share/rev_ros/config/nodes/ (or the file you pass), all under `namespace` (so
two stacks can run side by side). `task` picks the task of the simulated scene and that task's
bundled checkpoint unless `checkpoint` names another. Steer with a geometry_msgs/PointStamped on
`referring_point`, RViz's Publish Point tool with the shipped config (rviz:=true), or a click in
`rqt_image_view camera/color/image_raw` (mouse click box ticked): image_click_to_point turns it
into a point with the depth image (click:=false leaves that node out).

`ros2 launch` needs a full ROS install (launch_ros depends on composition_interfaces, which has no
PyPI wheel); on a PyPI-only install `rev demo` starts the same nodes.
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
    'click': ('true', 'start image_click_to_point: a click in rqt_image_view becomes a referring point'),
    'sim_params': (None, 'parameter file of sim_bridge_node'),
    'ik_params': (None, 'parameter file of ik_node'),
    'policy_params': (None, 'parameter file of policy_node'),
    'click_params': (None, 'parameter file of image_click_to_point'),
}
PARAM_FILES = {'sim_params': 'sim_bridge.yaml', 'ik_params': 'ik_node.yaml', 'policy_params': 'policy_node.yaml',
               'click_params': 'image_click_to_point.yaml'}


def default_value(name: str, share: str) -> str:
    """Default of a launch argument; parameter files default to share/config/nodes/<node>.yaml."""
    default = ARGUMENTS[name][0]
    return os.path.join(share, 'config', 'nodes', PARAM_FILES[name]) if default is None else default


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
    if values['click'].lower() == 'true':
        specs.append({'executable': 'image_click_to_point', 'namespace': ns, 'parameters': [values['click_params']]})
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
