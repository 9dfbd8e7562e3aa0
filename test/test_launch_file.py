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
    explicit = {s['executable']: s for s in module.node_specs(resolved(module, task='lift', checkpoint='/ckpt/mine'),
                                                              SHARE)}
    assert explicit['policy_node']['parameters'][1]['checkpoint'] == '/ckpt/mine'
    for name in ('lift', 'pick_place', 'push'):
        assert (ROOT / 'checkpoints' / name / 'config.json').is_file()


def test_namespace_params_files_and_sim_switch():
    module = load_launch_module()
    specs = module.node_specs(resolved(module, namespace='/left', sim='false', ik_params='/tmp/ik.yaml'), SHARE)
    assert [s['executable'] for s in specs] == ['ik_node', 'policy_node', 'image_click_to_point']
    assert all(s['namespace'] == 'left' for s in specs)
    assert specs[0]['parameters'] == ['/tmp/ik.yaml']
    assert specs[1]['parameters'][0] == f'{SHARE}/config/nodes/policy_node.yaml'
    assert specs[2]['parameters'] == [f'{SHARE}/config/nodes/image_click_to_point.yaml']
    for name in module.PARAM_FILES.values():
        assert (ROOT / 'config' / 'nodes' / name).is_file()


def test_click_node_runs_by_default_and_click_false_leaves_it_out():
    """A click in rqt_image_view steers with the default launch; click:=false starts the three nodes only."""
    module = load_launch_module()
    default = [s['executable'] for s in module.node_specs(resolved(module), SHARE)]
    assert default == ['sim_bridge_node', 'ik_node', 'policy_node', 'image_click_to_point']
    off = module.node_specs(resolved(module, click='false', click_params='/tmp/click.yaml'), SHARE)
    assert [s['executable'] for s in off] == ['sim_bridge_node', 'ik_node', 'policy_node']
    mine = module.node_specs(resolved(module, click_params='/tmp/click.yaml'), SHARE)
    assert mine[-1]['parameters'] == ['/tmp/click.yaml']
    setup = (ROOT / 'setup.py').read_text()
    assert "'image_click_to_point': 'rev_ros.nodes.image_click_to_point:main'" in setup


def test_every_argument_is_described():
    module = load_launch_module()
    assert {'task', 'seed', 'checkpoint', 'namespace', 'rviz', 'click', 'sim_params', 'ik_params', 'policy_params',
            'click_params'} <= set(module.ARGUMENTS)
    assert all(text for _default, text in module.ARGUMENTS.values())
