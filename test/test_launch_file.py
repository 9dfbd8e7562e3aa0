"""launch/rev.launch.py without launch_ros (no PyPI wheel): its arguments and the nodes it would
start, resolved the way `ros2 launch rev_ros rev.launch.py task:=lift namespace:=left` does."""
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHARE = '/opt/ws/install/rev_ros/share/rev_ros'


def load_launch_module():
    spec = importlib.util.spec_from_file_location('rev_launch', ROOT / 'launch' / 'rev.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)   # the launch imports live inside generate_launch_description
    return module


def resolved(module, **given):
    values = {name: module.default_value(name, SHARE) for name in module.ARGUMENTS}
    values.update(given)
    return values


def test_task_selects_that_tasks_bundled_checkpoint():
    module = load_launch_module()
    specs = {s['executable']: s for s in module.node_specs(resolved(module, task='lift'), SHARE)}
    assert specs['policy_node']['parameters'][1]['checkpoint'] == f'{SHARE}/checkpoints/lift'
    assert specs['sim_bridge_node']['parameters'][1] == {'task': 'lift', 'seed': 1000}
    explicit = module.node_specs(resolved(module, task='lift', checkpoint='/ckpt/mine'), SHARE)
    assert explicit[-1]['parameters'][1]['checkpoint'] == '/ckpt/mine'
    for name in ('lift', 'pick_place', 'push'):
        assert (ROOT / 'checkpoints' / name / 'config.json').is_file()


def test_namespace_params_files_and_sim_switch():
    module = load_launch_module()
    specs = module.node_specs(resolved(module, namespace='/left', sim='false', ik_params='/tmp/ik.yaml'), SHARE)
    assert [s['executable'] for s in specs] == ['ik_node', 'policy_node']
    assert all(s['namespace'] == 'left' for s in specs)
    assert specs[0]['parameters'] == ['/tmp/ik.yaml']
    assert specs[1]['parameters'][0] == f'{SHARE}/config/nodes/policy_node.yaml'
    for name in ('sim_bridge.yaml', 'ik_node.yaml', 'policy_node.yaml'):
        assert (ROOT / 'config' / 'nodes' / name).is_file()


def test_every_argument_is_described():
    module = load_launch_module()
    assert {'task', 'seed', 'checkpoint', 'namespace', 'rviz', 'sim_params', 'ik_params', 'policy_params'} <= set(
        module.ARGUMENTS)
    assert all(text for _default, text in module.ARGUMENTS.values())
