"""Path, MarkerArray and DiagnosticStatus builders: structure and values."""
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Path
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import MarkerArray
from visualization_msgs.msg import Marker

from rev_msgs_py.status import make_status, status_level, status_values
from rev_msgs_py.viz import (
    GREEN, ORANGE, anchors_marker, delete_all_marker, make_marker_array, make_path,
    referring_point_marker, tcp_path_marker, text_marker)


def test_path_structure():
    poses = np.zeros((4, 7))
    poses[:, 0] = np.linspace(0.1, 0.4, 4)
    poses[:, 2] = 0.2
    poses[:, 6] = 1.0
    path = make_path(poses, 'base_link', stamp=2.0)
    assert path.header.frame_id == 'base_link' and path.header.stamp.sec == 2
    assert len(path.poses) == 4
    for row, ps in zip(poses, path.poses):
        assert ps.header.frame_id == 'base_link'
        assert (ps.pose.position.x, ps.pose.position.z, ps.pose.orientation.w) == (row[0], 0.2, 1.0)


def test_marker_array_structure():
    points = np.array([[0.1, 0.0, 0.2], [0.2, 0.1, 0.2], [0.3, 0.1, 0.25]])
    markers = make_marker_array(
        referring_point_marker([0.3, 0.1, 0.25], stamp=1.0),
        tcp_path_marker(points, width=0.004),
        anchors_marker(points, highlight=1),
        text_marker('k = 1', [0.3, 0.1, 0.35]),
        clear_first=True).markers
    assert [m.action for m in markers] == [Marker.DELETEALL] + [Marker.ADD] * 4
    sphere, line, anchors, text = markers[1:]
    assert sphere.type == Marker.SPHERE and sphere.pose.position.z == 0.25 and sphere.scale.x > 0
    assert line.type == Marker.LINE_STRIP and len(line.points) == 3 and line.scale.x == 0.004
    assert anchors.type == Marker.SPHERE_LIST and len(anchors.points) == len(anchors.colors) == 3
    colors = [(c.r, c.g, c.b, c.a) for c in anchors.colors]
    assert colors[1] == pytest.approx(ORANGE) and colors[0] == colors[2] == pytest.approx(GREEN)
    assert text.type == Marker.TEXT_VIEW_FACING and text.text == 'k = 1' and text.scale.z > 0
    for m in markers[1:]:
        assert m.header.frame_id == 'base_link' and m.pose.orientation.w == 1.0 and m.color.a > 0
    assert len({(m.ns, m.id) for m in markers[1:]}) == 4  # distinct keys: no marker overwrites another


def test_delete_all_marker():
    assert delete_all_marker().action == Marker.DELETEALL
    assert make_marker_array().markers == []


def test_status_roundtrip():
    msg = make_status('policy_node', 'warn', 'point unreachable',
                      {'k': 3, 'distance_m': math.pi, 'active': True})
    assert msg.level == DiagnosticStatus.WARN and status_level(msg) == 'warn'
    assert msg.name == 'policy_node' and msg.message == 'point unreachable'
    assert status_values(msg) == {'k': '3', 'distance_m': '3.14159', 'active': 'true'}
    assert status_level(make_status('x', 'ok', '')) == 'ok'
    assert make_status('x', 'error', 'e').level == DiagnosticStatus.ERROR


def test_status_rejects_unknown_level():
    with pytest.raises(ValueError, match="'fatal'"):
        make_status('x', 'fatal', '')


def test_builders_survive_wire_serialisation():
    """The CDR round trip the middleware performs keeps every field (catches wrong field types)."""
    points = np.array([[0.1, 0.0, 0.2], [0.2, 0.1, 0.2]])
    array = make_marker_array(anchors_marker(points, highlight=0), text_marker('x', points[0]))
    back = deserialize_message(serialize_message(array), MarkerArray)
    assert back == array
    path = make_path(np.tile([0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0], (3, 1)), stamp=1.5)
    assert deserialize_message(serialize_message(path), Path) == path
    status = make_status('n', 'error', 'bad', {'a': 1})
    assert deserialize_message(serialize_message(status), DiagnosticStatus) == status
