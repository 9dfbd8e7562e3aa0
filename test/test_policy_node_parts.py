"""The parts policy_node wires together, each built with fakes and plain messages, no DDS: the live
inputs and their hold reasons, the point inbox, the segment feeder's splice, the view's status
and markers."""
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip('rclpy')

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from rev_msgs_py.geometry import make_point_stamped, pose7_to_pose_stamped  # noqa: E402
from rev_msgs_py.joint_state import build_joint_state  # noqa: E402
from rev_msgs_py.status import status_level, status_values  # noqa: E402
from rev_ros.arm import robot  # noqa: E402
from rev_ros.nodes.live_inputs import JUMP_HOLD_S, LiveInputs  # noqa: E402
from rev_ros.nodes.point_inbox import PointInbox  # noqa: E402
from rev_ros.nodes.policy_config import PolicyNodeConfig, known_frames  # noqa: E402
from rev_ros.nodes.policy_view import REJECTED_MARKER_ID, PolicyView, ViewFacts  # noqa: E402
from rev_ros.nodes.status_board import StatusBoard  # noqa: E402
from rev_ros.rollout.observation import LiveObservation  # noqa: E402
from rev_ros.rollout.planner_thread import PlanRequest, PlanResult  # noqa: E402
from rev_ros.rollout.segment_feeder import SegmentFeeder  # noqa: E402
from rev_ros.rollout.target_stream import TargetStream  # noqa: E402

HOME = np.array([0.0, 0.2, -0.2, 0.0, 0.3, 0.0])


class Clock:
    """A monotonic clock the test moves."""

    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t


class Recorder:
    """Records every call's arguments."""

    def __init__(self):
        self.calls = []

    def __call__(self, *args, **kwargs):
        self.calls.append(args + tuple(kwargs.values()))

    def texts(self):
        return [str(c[0]) for c in self.calls]


# ---- live inputs ------------------------------------------------------------------------
def _inputs(clock, active=True, ik_publishers=0):
    accept = SimpleNamespace(check=lambda q, t: SimpleNamespace(accepted=True, reason='', jumped=False))
    color = SimpleNamespace(rgb=np.zeros((4, 4, 3), np.uint8), last_time=clock())
    state = SimpleNamespace(active=active, ik=ik_publishers, jumps=[], tcps=[])
    inputs = LiveInputs(lambda: PolicyNodeConfig(), color, None, lambda q: np.r_[np.asarray(q)[:3], 0, 0, 0, 1],
                        accept, np.ones(6), Recorder(), lambda: state.ik, lambda: state.active, state.jumps.append,
                        lambda tcp, t: state.tcps.append(tcp), clock=clock)
    return inputs, state


def _joints(q):
    return build_joint_state(list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT], list(q) + [0.05])


def test_live_inputs_hold_for_stale_joints_a_gone_arm_side_and_a_jump():
    clock = Clock()
    inputs, state = _inputs(clock)
    assert inputs.hold_reason()[0] == 'holding_stale_joint_states' and not inputs.ready()
    inputs.on_joint_state(_joints(HOME))
    assert inputs.hold_reason() == ('', '') and inputs.ready()
    assert inputs.gripper_m == pytest.approx(0.05) and len(state.tcps) == 1
    state.ik = 1
    inputs.watch_ik()
    state.ik = 0
    assert inputs.hold_reason()[0] == 'holding_arm_side_gone'
    state.ik = 1
    inputs.on_joint_state(_joints(HOME + [0.2, 0, 0, 0, 0, 0]))  # 20 cm in no time: a teleport
    assert state.jumps and 'the arm jumped 20.0 cm' in state.jumps[0]
    assert inputs.hold_reason()[0] == 'holding_arm_jumped'
    inputs.on_ik_status(DiagnosticStatus(values=[KeyValue(key='status', value='resyncing')]))
    assert inputs.hold_reason()[0] == 'holding_arm_resyncing'
    clock.t += max(JUMP_HOLD_S, 1.6)
    inputs.on_joint_state(_joints(HOME + [0.2, 0, 0, 0, 0, 0]))
    assert inputs.hold_reason()[0] == 'holding_stale_camera'


def test_live_inputs_reject_a_malformed_joint_state_and_ignore_jumps_between_episodes():
    clock = Clock()
    inputs, state = _inputs(clock, active=False)
    inputs.on_joint_bytes(b'\x00\x01 not cdr')
    assert 'not a sensor_msgs/JointState' in inputs.warn.texts()[0]
    inputs.on_joint_state(_joints(HOME))
    inputs.on_joint_state(_joints(HOME + [0.3, 0, 0, 0, 0, 0]))
    assert not state.jumps and not state.tcps and inputs.tcp_pose[0] == pytest.approx(0.3)


def test_live_inputs_hold_for_stale_depth_and_observe_it():
    clock = Clock()
    inputs, _ = _inputs(clock)
    inputs.depth = SimpleNamespace(depth=None, camera=None, hold_reason=lambda: ('holding_stale_depth', 'no depth'))
    inputs.on_joint_state(_joints(HOME))
    assert not inputs.ready() and inputs.hold_reason()[0] == 'holding_stale_depth' and inputs.frames_stale()
    inputs.depth = SimpleNamespace(depth=np.ones((4, 4)), camera='model', hold_reason=lambda: ('', ''))
    assert inputs.ready() and inputs.hold_reason() == ('', '') and not inputs.frames_stale()
    obs = inputs.observation(clock() + 0.5)
    assert obs.camera == 'model' and obs.depth.shape == (4, 4) and obs.time_s == pytest.approx(clock() + 0.5)
    np.testing.assert_allclose(obs.tcp_pose[:3], HOME[:3])


# ---- point inbox ------------------------------------------------------------------------
def _inbox(cfg=None):
    cfg = cfg or PolicyNodeConfig()
    got = SimpleNamespace(points=[], rejected=0, sent=[])
    warn = Recorder()

    def rejected():
        got.rejected += 1
    inbox = PointInbox(lambda: cfg, lambda: known_frames(cfg), warn, got.points.append, rejected, got.sent.append,
                       clock=Clock())
    return inbox, got, warn


def test_inbox_refuses_a_nan_point_and_an_unknown_frame_with_a_reason():
    inbox, got, warn = _inbox()
    inbox.on_point(make_point_stamped([float('nan'), 0.0, 0.2]))
    assert 'must be finite' in warn.calls[-1][0] and warn.calls[-1][1] == 'invalid_point'
    assert inbox.rejected[1] is None  # no position to show a marker at
    inbox.on_point(make_point_stamped([0.3, 0.0, 0.2], frame_id='camera_link'))
    text = warn.calls[-1][0]
    assert 'unknown' in text and 'frame_aliases' in text
    np.testing.assert_allclose(inbox.rejected[1], [0.3, 0.0, 0.2])
    inbox.on_point(make_point_stamped([2.0, 0.0, 2.0]))
    assert 'outside workspace' in warn.calls[-1][0] and warn.calls[-1][1] == 'out_of_workspace'
    assert got.points == [] and got.rejected == 3
    inbox.on_point(make_point_stamped([0.3, 0.0, 0.2]))
    assert len(got.points) == 1 and np.allclose(got.points[0][0], [0.3, 0.0, 0.2])


def test_inbox_refuses_a_long_path_by_its_size_and_a_bad_point_rejects_the_whole_path():
    inbox, got, warn = _inbox()
    path = Path()
    path.header.frame_id = 'base_link'
    path.poses = [pose7_to_pose_stamped([0.28, 0.05, 0.2, 0, 0, 0, 1], 'base_link') for _ in range(500)]
    inbox.on_path_bytes(serialize_message(path))
    assert 'bytes, more than max_path_points (16) poses can take' in warn.calls[-1][0]
    path.poses = path.poses[:17]
    inbox.on_path(path)
    assert '17 poses, more than max_path_points (16)' in warn.calls[-1][0]
    path.poses = [pose7_to_pose_stamped([0.28, 0.05, 0.2, 0, 0, 0, 1], 'base_link'),
                  pose7_to_pose_stamped([0.28, 0.05, 0.2, 0, 0, 0, 1], 'map')]
    inbox.on_path_bytes(serialize_message(path))
    assert warn.calls[-1][0].startswith('referring path point 1 rejected') and got.points == []
    path.poses = path.poses[:1] * 2
    inbox.on_path_bytes(serialize_message(path))
    assert len(got.points) == 1 and len(got.points[0]) == 2


def test_inbox_tells_a_new_list_from_a_moved_one_and_coalesces_the_waiting_list():
    inbox, got, _ = _inbox()
    p = np.array([0.3, 0.0, 0.2])
    assert inbox.offer([p]) is True
    assert inbox.offer([p]) is None  # the same list, nothing waiting: nothing to do
    assert inbox.offer([p + [0.01, 0, 0]]) is False  # moved within retarget_m: keeps its slots
    assert inbox.offer([p + [0.2, 0, 0]]) is True
    assert ('track', inbox.clock(), None) in got.sent  # a new list restarts the point track
    inbox.queue([p], True)
    inbox.queue([p + [0.01, 0, 0]], False)
    points, new, _t = inbox.take()
    assert new is True and np.allclose(points[0], p + [0.01, 0, 0]) and inbox.pending_points is None


# ---- segment feeder ---------------------------------------------------------------------
class FakePlanner:
    """Straight lines of 8 targets, 1 cm apart: along +x from the measured pose for a reset or a
    step (a step continues the last chunk), along +y from the given pose for a splice."""

    def __init__(self):
        self.busy, self.done, self.requests, self._result, self._end = False, False, [], None, None

    def submit(self, obs, kind='step', points=None, seq=None, new=None, t=None):
        req = PlanRequest(kind, obs, points, seq, new=new, t=t)
        self.requests.append(req)
        start = np.asarray(obs.tcp_pose, float) if kind != 'step' else self._end
        step = np.array([0.0, 0.01, 0.0]) if kind == 'splice' else np.array([0.01, 0.0, 0.0])
        chunk = [(np.r_[start[:3] + step * (m + 1), start[3:]], 0.08) for m in range(8)]
        self._end = chunk[-1][0]
        segment = SimpleNamespace(i=len(self.requests), k=None, ks=[], anchors=np.zeros((3, 7)))
        self._result, self.busy = PlanResult(req, chunk, segment, 0.01), True

    def poll(self):
        result, self._result, self.busy = self._result, None, False
        return result

    def invalidate(self):
        self._result, self.busy = None, False


class FakePlayer:
    def __init__(self):
        self.sent, self.last_seq, self.dry_ticks = [], -1, 0

    def send(self, command):
        self.sent.append(command)

    def check(self, streaming):
        pass


def _feeder():
    import threading
    inbox, _, _ = _inbox()
    tcp = np.array([0.2, 0.0, 0.2, 0.0, 0.0, 0.0, 1.0])

    def observation(start, target=None):
        pose = tcp if target is None else target.pose
        return LiveObservation(None, pose.copy(), 0.08, None, None, None, start)
    inputs = SimpleNamespace(tcp_pose=tcp, gripper_m=0.08, observation=observation)
    shown = []
    feeder = SegmentFeeder(FakePlanner(), TargetStream(), inbox, inputs, lambda: PolicyNodeConfig(), lambda: True,
                           lambda: True, shown.append, lambda: None, Recorder(), Recorder(), threading.RLock(),
                           clock=Clock())
    feeder.attach(FakePlayer())
    return feeder, shown


def test_feeder_holds_the_first_plan_back_then_queues_both():
    feeder, shown = _feeder()
    feeder.restart(0)
    feeder.submit()
    feeder.collect()
    assert len(feeder.stream) == 0 and shown, 'the first plan is shown but held back'
    feeder.submit()
    feeder.collect()
    assert len(feeder.stream) == 16 and [r.kind for r in feeder.planner.requests] == ['reset', 'step']
    assert any(c[0] == 'append' for c in feeder.player.sent)


def test_feeder_splices_a_new_plan_in_without_a_jump():
    feeder, _ = _feeder()
    feeder.restart(0)
    for _ in range(2):
        feeder.submit()
        feeder.collect()
    feeder.player.last_seq = 3  # the player streamed four targets
    feeder.tick()
    assert feeder.stream.last.seq == 3 and len(feeder.stream) == 12
    feeder.inbox.queue([np.array([0.3, 0.1, 0.2])], True)
    feeder.submit()
    req = feeder.planner.requests[-1]
    assert req.kind == 'splice' and req.seq is not None and req.new is True
    np.testing.assert_allclose(req.obs.tcp_pose, next(t.pose for t in feeder.stream.queue if t.seq == req.seq))
    feeder.collect()
    xyz = np.array([feeder.stream.last.pose[:3]] + [t.pose[:3] for t in feeder.stream.queue])
    steps = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    # the blend turns the corner (+x to +y) within two plan steps; a plan from the measured tcp
    # instead of the target it is spliced after would jump 6 cm
    assert steps.max() < 0.02, f'the target jumped at the splice: {np.round(steps, 4)}'
    assert xyz[-1][1] > 0.07, 'the spliced plan (along +y) is not in the queue'
    assert any(c[0] == 'splice' and c[1] == req.seq for c in feeder.player.sent)


# ---- view and status --------------------------------------------------------------------
def test_view_builds_the_status_and_markers_from_a_state():
    clock = Clock()
    board = StatusBoard(clock=clock)
    board.state = 'running'
    facts = ViewFacts(points=[np.array([0.3, 0.0, 0.2])], passed=[False], queued=5, dry_ticks=2, last_step_ms=12.34,
                      checkpoint='ckpt', rejected=(clock(), np.array([0.3, 0.1, 0.2]), 'referring point rejected: x'))
    out = SimpleNamespace(anchors=[], markers=[], status=[], wakes=0)

    def wake():
        out.wakes += 1
    view = PolicyView('policy_node', lambda: 'base_link', Time, out.anchors.append, out.markers.append,
                      out.status.append, board, lambda: facts, wake, clock=clock)
    view.show(SimpleNamespace(i=3, k=7, ks=[7], anchors=np.tile([0.2, 0, 0.2, 0, 0, 0, 1], (9, 1))))
    assert out.wakes == 1 and view.step_index == 3
    view.show_status()
    msg = out.status[-1]
    values = status_values(msg)
    assert msg.name == 'policy_node' and status_level(msg) == 'ok' and msg.message == 'running'
    assert values['state'] == 'running' and values['episode_step'] == '3' and values['k'] == '7'
    assert values['referring_point'] == '[0.3, 0.0, 0.2]' and values['ks'] == '[7]'
    assert values['queued_targets'] == '5' and values['dry_ticks'] == '2' and values['last_step_ms'] == '12.3'
    board.warn('hold', 'no camera image for 0.5 s: holding the arm')
    view.show_status()
    assert status_level(out.status[-1]) == 'warn' and 'no camera image' in status_values(out.status[-1])['warnings']
    view.on_show_plan()
    assert len(out.anchors) == 1 and len(out.anchors[0].poses) == 9
    texts = {m.id: m.text for m in out.markers[-1].markers if m.text}
    assert texts[0] == 'k = 7' and texts[REJECTED_MARKER_ID] == 'referring point rejected: x'
    clock.t += board.hold_s + 1.0  # the rejection left the status: its marker goes too
    assert REJECTED_MARKER_ID not in {m.id for m in view.markers() if m.text}
