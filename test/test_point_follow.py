"""The targets around a moving point's anchor follow the point as they are streamed
(rev_ros.rollout.point_follow): the weights, the offset, the track, and the controller's
live_target, the one the in-process rollout and policy_node both use."""
import numpy as np

from rev_core.policy import Segment
from rev_ros.rollout.point_follow import PointTrack, follow_offset, follow_weights, shifted
from rev_ros.rollout.policy_controller import ControllerConfig, PolicyController
from rev_ros.rollout.target_stream import TargetStream

DT = 1.0 / 30.0
V = np.array([0.0, -0.1, 0.0])  # 10 cm/s along -y
N1, N2 = 6, 5


def _segment(i, ks, point, n1=N1):
    anchors = np.zeros((n1, 8))
    anchors[:, 6] = 1.0
    anchors[:, 0] = np.linspace(0.2, 0.4, n1)
    for k in ks:
        anchors[k, :3] = point
    poses = np.zeros((N2, 7))
    poses[:, 6] = 1.0
    poses[:, :3] = np.linspace(anchors[i, :3], anchors[i + 1, :3], N2)
    return Segment(poses, np.zeros(N2), i, anchors, ks[0] if ks else None, ks=list(ks))


def _track_moving(p0, until, dt=DT):
    track = PointTrack()
    for t in np.arange(0.0, until + 1e-9, dt):
        track.add(t, [p0 + V * t])
    return track


def test_the_track_predicts_by_constant_velocity_and_stops_extrapolating():
    p0 = np.array([0.3, 0.1, 0.2])
    track = _track_moving(p0, 0.4)
    np.testing.assert_allclose(track.velocity()[0], V, atol=1e-9)
    np.testing.assert_allclose(track.where(0, 0.5), p0 + V * 0.5, atol=1e-9)
    np.testing.assert_allclose(track.where(0, 30.0), p0 + V * (0.4 + track.window_s), atol=1e-9)
    assert track.where(1, 0.5) is None  # no such point
    one = PointTrack()
    one.add(0.0, [p0])
    assert one.velocity() is None and one.where(0, 1.0) is None  # seen once: no velocity
    empty = PointTrack()  # an empty list (a nav_msgs/Path without poses) is a list too
    empty.add(0.0, [])
    empty.add(0.1, [])
    assert empty.velocity().shape == (0, 3) and empty.where(0, 0.2) is None


def test_weights_rise_to_the_anchor_hold_through_the_dwell_and_fall_over_the_next_segment():
    point = np.array([0.3, 0.0, 0.25])
    seg = _segment(1, [2], point)
    dwell = 3
    poses = list(seg.poses[1:]) + [seg.poses[-1]] * dwell  # as time scaling appends the dwell
    into = follow_weights(seg, poses)
    w_in = [e[0][1] for e in into]
    assert all(e[0][0] == 0 and np.array_equal(e[0][2], point) for e in into)
    assert np.all(np.diff(w_in) >= 0) and 0 < w_in[0] < 0.5
    assert w_in[N2 - 2:] == [1.0] * (dwell + 1)  # the anchor target and its dwell
    out = follow_weights(_segment(2, [2], point), list(_segment(2, [2], point).poses[1:]))
    w_out = [e[0][1] if e else 0.0 for e in out]
    assert np.all(np.diff(w_out) <= 0) and w_out[0] > 0.5 and w_out[-1] == 0.0
    assert abs(w_in[-1] - w_out[0]) < 0.5  # continuous to a step of one target
    far = follow_weights(_segment(0, [3], point), list(_segment(0, [3], point).poses[1:]))
    assert far == [()] * (N2 - 1)  # not next to the point's anchor
    assert follow_weights(_segment(0, [], point), list(seg.poses[1:])) == [()] * (N2 - 1)


def test_offset_moves_the_anchor_target_to_where_the_point_will_be_and_is_capped():
    p0 = np.array([0.3, 0.1, 0.2])
    track = _track_moving(p0, 0.3)
    entries = ((0, 1.0, p0.copy()),)
    offset = follow_offset(entries, track, 0.3, 0.1, 0.08)
    np.testing.assert_allclose(offset, V * 0.4, atol=1e-9)  # p(0.3 + 0.1) - the planned p0
    half = follow_offset(((0, 0.5, p0.copy()),), track, 0.3, 0.1, 0.08)
    np.testing.assert_allclose(half, 0.5 * V * 0.4, atol=1e-9)
    capped = follow_offset(entries, track, 0.3, 0.1, 0.02)
    np.testing.assert_allclose(np.linalg.norm(capped), 0.02, atol=1e-12)
    still = PointTrack()
    for t in np.arange(0.0, 0.3, DT):
        still.add(t, [p0])
    np.testing.assert_array_equal(shifted(np.r_[p0, 0, 0, 0, 1], follow_offset(entries, still, 0.3, 0.1, 0.08)),
                                  np.r_[p0, 0, 0, 0, 1])  # a still point: the planned target exactly
    pose = np.r_[p0, 0, 0, 0, 1]
    assert shifted(pose, None) is pose


class _StubPolicy:
    """The policy side PolicyController reads (one segment that ends at the point's anchor)."""

    def __init__(self, point):
        self.done, self.ks, self.n2, self.i, self._restart = False, [None], N2, 0, False
        self.points, self.segment_point = [], np.asarray(point, dtype=float)

    def reset(self, *_):
        pass

    def set_referring_points(self, points, new=None):
        self.points = [np.asarray(p, dtype=float) for p in points]
        return 'retargeted' if self.ks[0] is not None else 'new'

    def step(self, _obs):
        self.ks = [1]
        self.i += 1
        return _segment(0, [1], self.segment_point)


class _Obs:
    rgb, gripper_m, time_s = None, 0.08, 0.0
    tcp_pose = np.array([0.2, 0.0, 0.2, 0.0, 0.0, 0.0, 1.0])


def test_live_target_follows_a_point_that_moved_after_its_anchor_was_planned():
    """A point at slot 1 is planned where it was first seen; it then moves at 10 cm/s. The
    anchor target goes out where the point is one servo lag later, the earlier ones part way."""
    p0 = np.array([0.3, 0.1, 0.2])
    cfg = ControllerConfig(control_dt=DT, time_scale_referring=False, lead_moving_points=False)
    ctl = PolicyController(_StubPolicy(p0), cfg)
    ctl.set_referring_points([p0], t=0.0)
    chunk = ctl.next_chunk(_Obs())
    assert len(chunk) == N2 - 1 and np.array_equal(chunk[-1][0][:3], p0)
    lived = []
    for m, (pose, _) in enumerate(chunk):
        t = (m + 1) * DT
        ctl.set_referring_points([p0 + V * t], t=t)
        lived.append(ctl.live_target(m, pose, t))
    np.testing.assert_allclose(lived[-1][:3], p0 + V * (N2 - 1 + 3) * DT, atol=1e-9)  # p(t + 0.1 s)
    np.testing.assert_array_equal(lived[-1][3:], chunk[-1][0][3:])  # the rotation is the plan's
    shifts = [np.linalg.norm(lv[:3] - c[0][:3]) for lv, c in zip(lived, chunk)]
    assert np.all(np.diff(shifts) > 0)  # more and more of the point's move near the anchor
    off = PolicyController(_StubPolicy(p0), ControllerConfig(control_dt=DT, time_scale_referring=False,
                                                             follow_moving_points=False))
    off.set_referring_points([p0], t=0.0)
    plain = off.next_chunk(_Obs())
    off.set_referring_points([p0 + V * DT], t=DT)
    assert off.live_target(N2 - 2, plain[-1][0], 4 * DT) is plain[-1][0]


def test_stream_keeps_follow_entries_through_push_splice_and_a_new_list():
    stream = TargetStream()
    pose = np.array([0.3, 0.0, 0.2, 0.0, 0.0, 0.0, 1.0])
    entry = ((0, 1.0, pose[:3].copy()),)
    stream.push([(pose, 0.08)] * 3, [(), entry, entry])
    assert [t.follow for t in stream.queue] == [(), entry, entry]
    stream.splice(stream.queue[0].seq, [(pose, 0.08)] * 4, [()] * 3 + [entry])
    assert [bool(t.follow) for t in stream.queue] == [False, False, False, False, True]
    stream.stop_following()
    assert all(t.follow == () for t in stream.queue)
