"""RViz message builders: anchor paths (nav_msgs/Path) and markers (visualization_msgs/MarkerArray).

Marker namespaces are constants so a node can replace or delete its own markers by (ns, id).
"""
import numpy as np
from geometry_msgs.msg import Point
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from rev_msgs_py.geometry import pose7_to_pose_stamped
from rev_msgs_py.time import as_stamp
from rev_msgs_py.topics import BASE_FRAME

NS_REFERRING_POINT = 'referring_point'
NS_TCP_PATH = 'tcp_path'
NS_ANCHORS = 'anchors'
NS_TEXT = 'text'

# RGBA colours; components are exact in float32 (ColorRGBA's type), so they survive the wire unchanged.
RED = (1.0, 0.125, 0.125, 1.0)
GREEN = (0.125, 0.75, 0.25, 1.0)
BLUE = (0.25, 0.5, 1.0, 1.0)
ORANGE = (1.0, 0.625, 0.0, 1.0)
WHITE = (1.0, 1.0, 1.0, 1.0)


def _color(rgba) -> ColorRGBA:
    r, g, b, a = (float(v) for v in rgba)
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _points(points) -> list:
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in points]


def _marker(ns: str, marker_id: int, marker_type: int, frame_id: str, stamp, scale, rgba) -> Marker:
    marker = Marker(header=Header(frame_id=frame_id, stamp=as_stamp(stamp)), ns=ns, id=int(marker_id),
                    type=marker_type, action=Marker.ADD)
    marker.pose.orientation.w = 1.0
    marker.scale.x, marker.scale.y, marker.scale.z = (float(s) for s in scale)
    marker.color = _color(rgba)
    return marker


def make_path(poses, frame_id: str = BASE_FRAME, stamp=None) -> Path:
    """nav_msgs/Path of N poses.

    Args:
        poses: (N, 7) x y z qx qy qz qw in frame_id (m).
        frame_id: frame of the path and of every pose in it.
        stamp: None, float seconds or builtin_interfaces/Time (used for all poses).

    Returns:
        nav_msgs/Path with N PoseStamped.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 7)
    header = Header(frame_id=frame_id, stamp=as_stamp(stamp))
    return Path(header=header, poses=[pose7_to_pose_stamped(p, frame_id, header.stamp) for p in poses])


def referring_point_marker(point, frame_id: str = BASE_FRAME, stamp=None, diameter: float = 0.03,
                           rgba=RED, marker_id: int = 0) -> Marker:
    """Sphere at the referring point (3,) m."""
    marker = _marker(NS_REFERRING_POINT, marker_id, Marker.SPHERE, frame_id, stamp, (diameter,) * 3, rgba)
    marker.pose.position = _points(point)[0]
    return marker


def tcp_path_marker(points, frame_id: str = BASE_FRAME, stamp=None, width: float = 0.005,
                    rgba=BLUE, marker_id: int = 0) -> Marker:
    """Line strip through a tcp path (N, 3) m; `width` is the line width in m."""
    marker = _marker(NS_TCP_PATH, marker_id, Marker.LINE_STRIP, frame_id, stamp, (width, 0.0, 0.0), rgba)
    marker.points = _points(points)
    return marker


def anchors_marker(points, highlight=None, frame_id: str = BASE_FRAME, stamp=None,
                   diameter: float = 0.015, rgba=GREEN, highlight_rgba=ORANGE, marker_id: int = 0) -> Marker:
    """Sphere list of anchor positions (N, 3) m; anchor `highlight` (e.g. the predicted slot k) stands out."""
    marker = _marker(NS_ANCHORS, marker_id, Marker.SPHERE_LIST, frame_id, stamp, (diameter,) * 3, rgba)
    marker.points = _points(points)
    marker.colors = [_color(highlight_rgba if i == highlight else rgba) for i in range(len(marker.points))]
    return marker


def text_marker(text: str, position, frame_id: str = BASE_FRAME, stamp=None, height: float = 0.03,
                rgba=WHITE, marker_id: int = 0) -> Marker:
    """View-facing text at position (3,) m; `height` is the letter height in m."""
    marker = _marker(NS_TEXT, marker_id, Marker.TEXT_VIEW_FACING, frame_id, stamp, (0.0, 0.0, height), rgba)
    marker.pose.position = _points(position)[0]
    marker.text = str(text)
    return marker


def delete_all_marker(frame_id: str = BASE_FRAME, stamp=None) -> Marker:
    """Marker with action DELETEALL (clears every marker of the publishing topic)."""
    return Marker(header=Header(frame_id=frame_id, stamp=as_stamp(stamp)), action=Marker.DELETEALL)


def make_marker_array(*markers: Marker, clear_first: bool = False) -> MarkerArray:
    """MarkerArray of the given markers, optionally preceded by a DELETEALL marker."""
    items = list(markers)
    if clear_first:
        frame = items[0].header.frame_id if items else BASE_FRAME
        stamp = items[0].header.stamp if items else None
        items.insert(0, delete_all_marker(frame, stamp))
    return MarkerArray(markers=items)
