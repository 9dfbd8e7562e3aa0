"""config/rviz/rev.rviz matches the nodes: fixed frame base_link, Publish Point on the policy's
referring_point topic, and every display on a topic the stack publishes (with its QoS)."""
import yaml

from rev_msgs_py import topics
from rev_ros.paths import config_path
from sim_bridge.description import DESCRIPTION_TOPIC


def load():
    return yaml.safe_load(config_path('rviz', 'rev.rviz').read_text())['Visualization Manager']


def test_fixed_frame_and_publish_point_tool():
    manager = load()
    assert manager['Global Options']['Fixed Frame'] == topics.BASE_FRAME
    tools = {t['Class']: t for t in manager['Tools']}
    assert tools['rviz_default_plugins/PublishPoint']['Topic']['Value'] == '/' + topics.REFERRING_POINT


def test_displays_use_the_stacks_topics():
    displays = {d['Class']: d for d in load()['Displays']}
    assert displays['rviz_default_plugins/RobotModel']['Description Topic']['Value'] == '/' + DESCRIPTION_TOPIC
    assert displays['rviz_default_plugins/MarkerArray']['Topic']['Value'] == '/' + topics.MARKERS
    assert displays['rviz_default_plugins/Path']['Topic']['Value'] == '/' + topics.ANCHORS
    image = displays['rviz_default_plugins/Image']['Topic']
    assert image['Value'] == '/' + topics.COLOR_IMAGE and image['Reliability Policy'] == 'Best Effort'
    for latched in ('rviz_default_plugins/MarkerArray', 'rviz_default_plugins/Path'):
        assert displays[latched]['Topic']['Durability Policy'] == 'Transient Local'
