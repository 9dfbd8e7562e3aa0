"""PointInbox: the referring points policy_node is sent, checked, and the list that waits for the planner.

A referring_point (one point) or a referring_path (several, in order, sized up from its
serialised bytes before it becomes Python objects) is taken into base_frame through the node's
known frames and checked against the workspace; a rejection is a warning naming the reason and
the `rejected` marker, and a path with one bad point is rejected whole. An accepted list goes to
`on_points`; `offer` says whether it is a new list or the current one moved (within `retarget_m`
per point: it keeps its slots), `queue` keeps the newest for the planner (the latest list wins)
until `take`. Messages come in through plain methods, so a test needs no DDS.
"""
import time

import numpy as np
from geometry_msgs.msg import PointStamped
from nav_msgs.msg import Path
from rclpy.serialization import deserialize_message

from rev_msgs_py.errors import MessageError
from rev_msgs_py.geometry import point_stamped_to_referring_point
from rev_ros.nodes.policy_config import check_workspace, unknown_frame_hint
from rev_ros.rollout.point_follow import PointTrack

PATH_BYTES_PER_POSE = 256  # a serialised PoseStamped is ~80 bytes plus its frame_id


class PointInbox:
    """Referring points in, checked; the list in force and the one waiting for the planner.

    Args:
        cfg: callable returning the node's PolicyNodeConfig (workspace, max_path_points, retarget_m).
        frames: callable returning the node's {frame: base_T_frame (4, 4)}.
        warn: warn(text, key) puts a warning on the node's status.
        on_points: called with an accepted list [(3,) in base_frame, m, ...].
        on_rejected: called after a rejection (the node shows it in the markers).
        send: hands the target player a command (where the points are seen: moving points).
        clock: monotonic time, s.
    """

    def __init__(self, cfg, frames, warn, on_points, on_rejected, send, clock=time.monotonic):
        self.cfg, self.frames, self.warn = cfg, frames, warn
        self.on_points, self.on_rejected, self.send, self.clock = on_points, on_rejected, send, clock
        self.points = []              # referring points in order (base_frame, m)
        self.pending_points = None    # newest list not yet handed to the planner (coalesced)
        self.pending_new = False      # some message since the last splice made that list a new one
        self.pending_t = None         # when that list arrived (monotonic s: the lead of moving points)
        self.track = PointTrack()     # where the points were seen, when (monotonic s): moving points
        self.rejected = None          # (time, position or None, text) of the last rejected point

    # ---- messages -----------------------------------------------------------------------
    def on_point(self, msg: PointStamped) -> None:
        point = self.accept(msg)
        if point is not None:
            self.on_points([point])

    def on_path_bytes(self, raw: bytes) -> None:
        """A referring path as CDR bytes: sized up before it becomes Python objects."""
        limit = PATH_BYTES_PER_POSE * (self.cfg().max_path_points + 1)
        if len(raw) > limit:
            self._reject_path(f'referring path rejected: {len(raw)} bytes, more than max_path_points '
                              f'({self.cfg().max_path_points}) poses can take')
            return
        try:
            msg = deserialize_message(raw, Path)
        except Exception as err:  # noqa: BLE001 - a malformed serialisation is bad input, not a crash
            self._reject_path(f'referring path rejected: not a nav_msgs/Path ({err})')
            return
        self.on_path(msg)

    def on_path(self, msg: Path) -> None:
        if len(msg.poses) > self.cfg().max_path_points:
            self._reject_path(f'referring path rejected: {len(msg.poses)} poses, more than max_path_points '
                              f'({self.cfg().max_path_points})')
            return
        points = []
        for n, pose in enumerate(msg.poses):
            stamped = PointStamped(header=pose.header if pose.header.frame_id else msg.header)
            stamped.point.x, stamped.point.y, stamped.point.z = (pose.pose.position.x, pose.pose.position.y,
                                                                 pose.pose.position.z)
            point = self.accept(stamped, f'referring path point {n}')
            if point is None:
                return  # the whole path is rejected
            points.append(point)
        self.on_points(points)

    def accept(self, msg: PointStamped, what: str = 'referring point'):
        """The point in base_frame (3,), or None after a rejection shown in the status and markers."""
        try:
            point = point_stamped_to_referring_point(msg, self.frames())
        except MessageError as err:
            hint = f'; {unknown_frame_hint(msg.header.frame_id)}' if 'unknown' in str(err) else ''
            self._reject(msg, f'{what} rejected: {err}{hint}', 'invalid_point')
            return None
        reason = check_workspace(point, self.cfg())
        if reason:
            self._reject(msg, f'{what} rejected: {reason}', 'out_of_workspace')
            return None
        return point

    def _reject(self, msg: PointStamped, text: str, key: str) -> None:
        p = np.array([msg.point.x, msg.point.y, msg.point.z], dtype=float)
        self.rejected = (self.clock(), p if np.all(np.isfinite(p)) and np.all(np.abs(p) < 100) else None, text)
        self.warn(text, key=key)
        self.on_rejected()

    def _reject_path(self, text: str) -> None:
        self.rejected = (self.clock(), None, text)
        self.warn(text, key='invalid_path')
        self.on_rejected()

    # ---- the list -----------------------------------------------------------------------
    def offer(self, points: list):
        """Make `points` the list in force (also where the player sees them move). Returns True for
        a new list (another count, or a point moved more than retarget_m), False for the current
        one moved, None when it is the current one unmoved and no list waits (nothing to do)."""
        same = len(points) == len(self.points) and all(
            np.linalg.norm(a - b) < 1e-6 for a, b in zip(points, self.points))
        new = len(points) != len(self.points) or any(
            np.linalg.norm(a - b) > self.cfg().retarget_m for a, b in zip(points, self.points))
        now = self.clock()
        if new:
            self.track.clear()
            self.send(('track', now, None))
        self.track.add(now, points)  # also a repeated position: a point that stops is seen stopping
        self.send(('track', now, np.asarray(points, dtype=float).reshape(-1, 3)))
        if same and self.pending_points is None:
            return None
        self.points = list(points)
        return new

    def queue(self, points: list, new: bool) -> None:
        """`points` wait for the planner (replacing a list that waited; `new` sticks until taken)."""
        self.pending_points, self.pending_t = list(points), self.clock()
        self.pending_new = self.pending_new or new

    def take(self) -> tuple:
        """(points, new, arrival time) of the waiting list, which no longer waits."""
        taken = self.pending_points, self.pending_new, self.pending_t
        self.drop_pending()
        return taken

    def drop_pending(self) -> None:
        """The waiting list was planned through (an episode's reset plans the list in force)."""
        self.pending_points, self.pending_new = None, False

    def clear(self, active: bool) -> None:
        """No points (rev/clear_point); in a running episode the empty list waits for the planner."""
        self.points = []
        if active:
            self.pending_points = []
