"""PolicyView: what policy_node shows of its plan and its state.

rev/anchors (a nav_msgs/Path of the anchor plan, published as soon as the global head is done
when the planner reports early anchors), rev/markers (the anchors with the current point's slot
highlighted, every point with its slot k, the tcp path, the last rejected point with the reason)
and rev/policy_status (a DiagnosticStatus: `status_values`). The node passes in the publishers'
publish functions, a stamp source and a `read` callable giving the ViewFacts, so a test builds
one with plain functions and reads the messages it would publish.
"""
import time
from dataclasses import dataclass, field

import numpy as np

from rev_msgs_py import viz
from rev_msgs_py.status import make_status

REJECTED_MARKER_ID = 900


@dataclass
class ViewFacts:
    """What the markers and the status show besides the plan, read from the node's parts.

    Args:
        points: the referring points in force, [(3,) m, ...] in base_frame.
        passed: per point, whether the stream took the arm through it.
        tcp_trace: the measured tcp positions of the episode, [(3,) m, ...].
        rejected: (monotonic s, position (3,) or None, text) of the last rejected point, or None.
        queued: targets queued. dry_ticks: ticks the player had no target.
        last_step_ms, last_replan_ms: the last planning step; new points -> their plan collected.
        checkpoint: the checkpoint directory.
    """

    points: list = field(default_factory=list)
    passed: list = field(default_factory=list)
    tcp_trace: list = field(default_factory=list)
    rejected: tuple | None = None
    queued: int = 0
    dry_ticks: int = 0
    last_step_ms: float = 0.0
    last_replan_ms: float = 0.0
    checkpoint: str = ''


def status_values(board, facts: ViewFacts, step_index: int, ks: list) -> dict:
    """The values of rev/policy_status (board: the node's StatusBoard; ks: the points' slots)."""
    points = [np.round(p, 4).tolist() for p in facts.points]
    return {
        'state': board.state, 'episode_step': step_index, 'last_step_ms': round(facts.last_step_ms, 1),
        'last_replan_ms': round(facts.last_replan_ms, 1),
        'referring_point': '' if not points else points[0],
        'k': '' if not ks or ks[0] is None else ks[0],
        'referring_points': '' if not points else points,
        'ks': '' if not ks else ['-' if k is None else k for k in ks],
        'passed': '' if not facts.passed else facts.passed,
        'queued_targets': facts.queued, 'dry_ticks': facts.dry_ticks, 'checkpoint': facts.checkpoint,
        'hint': board.note, 'warnings': '; '.join(board.active().values()),
    }


class PolicyView:
    """The plan shown (its step, the points' slots) and the messages that show it.

    Args:
        name: the reporter named in the status (the node's name).
        frame: callable returning the frame of every message (base_frame).
        stamp: callable returning the stamp for a message (builtin_interfaces/Time).
        publish_anchors, publish_markers, publish_status: publish a Path, a MarkerArray, a DiagnosticStatus.
        board: the node's StatusBoard (state, note, warnings).
        read: callable returning the ViewFacts now.
        wake: asks for `on_show_plan` on the node's executor (a plan was collected on another thread).
        clock: monotonic time, s.
    """

    def __init__(self, name, frame, stamp, publish_anchors, publish_markers, publish_status, board, read, wake,
                 clock=time.monotonic):
        self.name, self.frame, self.stamp = name, frame, stamp
        self.publish_anchors, self.publish_markers = publish_anchors, publish_markers
        self.publish_status = publish_status
        self.board, self.read, self.wake, self.clock = board, read, wake, clock
        self.step_index = 0
        self.ks = []                  # the points' slots, from the last plan
        self.early_anchors = None     # the anchors published early for the plan in flight, (n, 7)
        self.early_anchors_at = None  # when they went out, monotonic s
        self.anchor_positions = None  # (n, 3) of the plan shown
        self._plan_to_show = None

    def show(self, segment) -> None:
        """Make `segment` the plan shown (anchors, markers, status)."""
        if segment is not None:
            self.step_index = int(segment.i)
            self.ks = list(getattr(segment, 'ks', [segment.k]))
            self._plan_to_show = segment  # anchors and markers go out from the executor, not
            self.wake()                   # from the stream thread that collected it

    def on_early_anchors(self, anchors, _ks) -> None:
        """Planner thread: publish rev/anchors as soon as the global head is done (the local head
        and the splice follow); a failure is reported by publish_plan's own publish."""
        try:
            self.publish_anchors(viz.make_path(np.asarray(anchors)[:, :7], self.frame(), self.stamp()))
            self.early_anchors = np.asarray(anchors)[:, :7].copy()
            self.early_anchors_at = self.clock()
        except Exception:  # noqa: BLE001 - e.g. the node is shutting down
            self.early_anchors = None

    def on_show_plan(self) -> None:
        """Executor: publish the anchors and markers of the plan collected last (outside the
        stream lock: building a MarkerArray with the tcp trace takes milliseconds)."""
        segment, self._plan_to_show = self._plan_to_show, None
        if segment is not None:
            self.publish_plan(segment)

    def publish_plan(self, segment) -> None:
        """rev/anchors (unless the same anchors went out early) and the markers of `segment`."""
        anchors = np.asarray(segment.anchors)
        early, self.early_anchors = self.early_anchors, None
        if early is None or not np.array_equal(early, anchors[:, :7]):
            self.publish_anchors(viz.make_path(anchors[:, :7], self.frame(), self.stamp()))
        self.anchor_positions = anchors[:, :3]
        self.show_markers(segment.k)

    def markers(self, highlight=None) -> list:
        """Anchors (slot `highlight` highlighted), every point with its k, the tcp path, and the last
        rejected point with the reason (kept while it is on the status)."""
        stamp, frame, facts = self.stamp(), self.frame(), self.read()
        markers = []
        if self.anchor_positions is not None:
            markers.append(viz.anchors_marker(self.anchor_positions, highlight=highlight, frame_id=frame, stamp=stamp))
        for j, p in enumerate(facts.points):
            k = self.ks[j] if j < len(self.ks) else None
            passed = j < len(facts.passed) and facts.passed[j]
            markers.append(viz.referring_point_marker(p, frame, stamp, rgba=viz.GREEN if passed else viz.RED,
                                                      marker_id=j))
            label = f'{j + 1}: k = {"-" if k is None else k}' if len(facts.points) > 1 else f'k = {k}'
            markers.append(viz.text_marker(label + (' (passed)' if passed else ''), p + np.array([0, 0, 0.04]),
                                           frame, stamp, marker_id=j))
        if len(facts.tcp_trace) >= 2:
            markers.append(viz.tcp_path_marker(np.asarray(facts.tcp_trace), frame, stamp))
        rejected = facts.rejected
        if rejected is not None and self.clock() - rejected[0] <= self.board.hold_s and rejected[1] is not None:
            markers.append(viz.text_marker(rejected[2], rejected[1], frame, stamp, rgba=viz.ORANGE,
                                           marker_id=REJECTED_MARKER_ID))
        return markers

    def show_markers(self, highlight=None) -> None:
        """Publish rev/markers (nothing when there is nothing to show)."""
        markers = self.markers(highlight)
        if markers:
            self.publish_markers(viz.make_marker_array(*markers, clear_first=True))

    def status(self):
        """The DiagnosticStatus of rev/policy_status now."""
        values = status_values(self.board, self.read(), self.step_index, self.ks)
        return make_status(self.name, self.board.level(), self.board.message(), values)

    def show_status(self) -> None:
        self.publish_status(self.status())
