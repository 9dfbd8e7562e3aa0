"""Parameters as a ROS user sees them: every field described, read-only ones refused, live ones
validated and applied (rcl_interfaces semantics, through a real rclpy node)."""
import dataclasses
from dataclasses import dataclass, field

import pytest
import rclpy
from rclpy.parameter import Parameter

from rev_msgs_py.params import declare_from_dataclass, field_descriptions, watch_parameters
from rev_ros.cli.config_files import node_parameters

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('config_type', [p.config for p in node_parameters()], ids=lambda t: t.__name__)
def test_every_parameter_has_a_description(config_type):
    described = field_descriptions(config_type)
    missing = [f.name for f in dataclasses.fields(config_type) if not described.get(f.name)]
    assert missing == []


@dataclass
class DemoConfig:
    """A config for the test.

    Args:
        topic: a topic name.
        rate_hz: a rate, Hz.
        box: a box corner, m,
            over two lines.
    """

    topic: str = 'rev/x'
    rate_hz: float = 30.0
    box: list = field(default_factory=lambda: [0.1, 0.2])


@pytest.fixture
def node():
    context = rclpy.Context()
    rclpy.init(context=context)
    n = rclpy.create_node('param_test', context=context)
    yield n
    n.destroy_node()
    rclpy.shutdown(context=context)


def test_descriptors_read_only_and_range(node):
    cfg = declare_from_dataclass(node, DemoConfig(), read_only=('topic',), ranges={'rate_hz': (1.0, 100.0)})
    assert cfg == DemoConfig()
    desc = node.describe_parameter('box')
    assert desc.description == 'a box corner, m, over two lines.'
    assert node.describe_parameter('topic').read_only
    assert node.describe_parameter('rate_hz').floating_point_range[0].to_value == 100.0
    result = node.set_parameters([Parameter('topic', value='other')])[0]
    assert not result.successful
    result = node.set_parameters([Parameter('rate_hz', value=500.0)])[0]
    assert not result.successful   # outside the declared range


def test_live_change_is_validated_and_applied(node):
    holder = {'cfg': declare_from_dataclass(node, DemoConfig())}

    def validate(cfg):
        return '' if cfg.box[0] < cfg.box[1] else f'box lower {cfg.box[0]} must be below upper {cfg.box[1]}'

    watch_parameters(node, lambda: holder['cfg'], lambda cfg: holder.update(cfg=cfg), validate)
    refused = node.set_parameters([Parameter('box', value=[0.5, 0.2])])[0]
    assert not refused.successful and 'must be below' in refused.reason
    assert holder['cfg'].box == [0.1, 0.2]
    accepted = node.set_parameters([Parameter('box', value=[0.0, 0.3]), Parameter('rate_hz', value=50.0)])
    assert all(r.successful for r in accepted)
    assert holder['cfg'].box == [0.0, 0.3] and holder['cfg'].rate_hz == 50.0
