"""policy_node over real DDS, as a user steers it: a new point spliced in without a jump,
several points in order, a moving point, a referring anchor that waits for the arm, live
parameters over the SetParameters service, frame aliases and rejections shown as markers, and a
point after `done` kept for the next rev/reset.

The test process plays the robot (joint states + real rendered camera frames, as in
test_policy_node.py); the node runs with the shipped config/nodes/policy_node.yaml. Every test
starts from helpers.policy_user.known_state (a fresh episode, no points, the shipped
parameters), so none depends on another or on their order.
"""
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from std_srvs.srv import Trigger  # noqa: E402

from helpers.policy_user import known_state, policy_stack, restart, values  # noqa: E402
from rev_msgs_py.geometry import make_point_stamped  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module')
def stack(tmp_path_factory):
    with policy_stack(tmp_path_factory.mktemp('policy_node')) as running:
        yield running


@pytest.fixture
def user(stack):
    known_state(*stack)
    return stack


def _jumps(steps, floor_m: float = 0.03, cap_m: float = 0.06) -> list:
    """Steps (m, between consecutive targets) that are jumps: above floor_m and more than twice
    both neighbours (a discontinuity, not a fast stretch of a plan), or above cap_m at all.

    A plain 3 cm bound failed on smooth ramps: the fake arm never moves, so a plan lifts 21 cm
    in 8 targets (2.7 cm each, not a referring segment, so not time-scaled), and blended into a
    static old continuation with the smoothstep it peaks at 1.66x that speed (steps 1.8, 2.9,
    3.8, 4.4, 4.2, 3.4 cm, logged in the stream process)."""
    s = np.asarray(steps, float)
    out = []
    for i, step in enumerate(s):
        neighbours = [s[j] for j in (i - 1, i + 1) if 0 <= j < len(s)]
        if step > cap_m or (step > floor_m and all(step > 2.0 * n for n in neighbours)):
            out.append((i, round(float(step), 4)))
    return out


def _longest_run(flags) -> int:
    best = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


def _anchor_run(fake, point, since) -> int:
    """The longest run of streamed targets within 1 mm of `point` since `since`."""
    got = fake.target_positions(since)
    return _longest_run(np.linalg.norm(got - point, axis=1) < 1e-3) if len(got) else 0


def test_new_point_is_spliced_in_without_a_jump(user):
    _proc, fake = user
    first = np.array([0.25, 0.05, 0.15])
    t_first = time.monotonic()
    fake.point_pub.publish(make_point_stamped(first))
    assert fake.spin_until(lambda: fake.anchors_through(first, t_first), 20.0), 'the first point is not planned'
    t0 = time.monotonic()
    fake.spin_for(0.5)
    point = np.array([0.30, -0.10, 0.20])
    t1 = time.monotonic()
    fake.point_pub.publish(make_point_stamped(point))
    assert fake.spin_until(lambda: fake.anchors_through(point, t1), 20.0), 'new point not in the anchors'
    fake.spin_for(1.0)
    xyz = fake.target_positions(t0)
    steps = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    assert len(xyz) >= 30, 'the stream thinned out around the new point'
    assert not _jumps(steps), f'the commanded tcp jumped between two targets: {_jumps(steps)}'
    replan_ms = float(values(fake).get('last_replan_ms', 0.0))  # the re-plan's time, in the status
    assert 0.0 < replan_ms < 1000.0 * (time.monotonic() - t1), replan_ms


def test_path_points_get_increasing_slots(user):
    _proc, fake = user
    points = np.array([[0.28, 0.08, 0.22], [0.30, -0.08, 0.16]])
    t0, n0 = time.monotonic(), len(fake.markers)
    fake.publish_path(points)

    def both():
        ks = values(fake).get('ks')
        return isinstance(ks, list) and len(ks) == 2 and all(isinstance(k, int) for k in ks)
    assert fake.spin_until(both, 20.0), f'no two slots: {values(fake)}'
    ks = values(fake)['ks']
    assert ks[0] < ks[1]
    assert fake.spin_until(lambda: all(fake.anchors_through(p, t0) for p in points), 10.0)

    def labelled():  # the marker arrays since the path, as their text labels
        return [[m.text for m in arr.markers if m.text] for arr in fake.markers[n0:]]

    def both_labelled():  # one array shows both points with their slots (it may arrive after the anchors)
        return any(any(f'1: k = {ks[0]}' in t for t in texts) and any(f'2: k = {ks[1]}' in t for t in texts)
                   for texts in labelled())
    assert fake.spin_until(both_labelled, 10.0), labelled()[-3:]


def test_moving_point_keeps_its_slot(user):
    _proc, fake = user
    point = np.array([0.26, 0.12, 0.2])
    fake.point_pub.publish(make_point_stamped(point))
    assert fake.spin_until(lambda: values(fake).get('k') not in ('', None)
                           and values(fake).get('referring_point') == np.round(point, 4).tolist(), 20.0)
    k = values(fake)['k']
    for step in range(1, 200):   # a burst: 200 moves of 0.1 mm, far faster than the policy steps
        fake.point_pub.publish(make_point_stamped(point + [0.0, -0.0001 * step, 0.0]))
    t0 = time.monotonic()
    fake.spin_for(1.5)
    assert fake.targets_since(t0) >= 30, 'a burst of moving points slowed the stream'
    assert values(fake)['k'] == k or all(values(fake)['passed'])


def test_the_targets_at_a_moving_points_anchor_follow_it(user):
    """A point moving at 5 cm/s, published as a tracker would (every spin, with its position
    at that instant): around its anchor the streamed targets are where the point is one servo
    lag (point_lead_s) later, for the anchor target and its dwell (5 in a row within 2 mm).
    Planned targets cannot do that: a held anchor is one pose while the point moves 1.7 mm per
    target, so at most 3 of them are within 2 mm."""
    _proc, fake = user
    start, v, lead = np.array([0.30, 0.15, 0.22]), np.array([0.0, -0.05, 0.0]), 0.1
    t0 = time.monotonic()
    first = len(fake.targets)
    while time.monotonic() - t0 < 4.5:
        fake.point_pub.publish(make_point_stamped(start + v * (time.monotonic() - t0)))
        rclpy.spin_once(fake.node, timeout_sec=1 / 60)
    got = [(t, np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z]))
           for t, m in fake.targets[first:] if t >= t0 + 0.5]
    assert len(got) >= 60, f'only {len(got)} targets in 4 s'
    error = np.array([np.linalg.norm(p - (start + v * (t + lead - t0))) for t, p in got])
    run = _longest_run(error < 0.002)
    near = np.sort(error)[:8]
    assert run >= 5, (f'the longest run of targets within 2 mm of the moving point is {run} '
                      f'(the closest: {np.round(1000 * near, 1).tolist()} mm)')


def test_a_referring_anchor_waits_for_the_arm_up_to_reach_max_hold_s(user):
    """The fake arm never moves, so it never reaches the point: the anchor target is streamed
    for its dwell and then again for reach_max_hold_s (0.6 s, 18 targets at 30 Hz); with the
    wait switched off live (0 s) only the anchor and its 4 dwell targets hold it."""
    _proc, fake = user
    point = np.array([0.28, 0.08, 0.22])
    for hold_s, low, high in ((0.6, 5 + 15, 5 + 21), (0.0, 5, 5)):
        assert fake.set_param('reach_max_hold_s', hold_s).successful
        restart(fake)
        t0 = time.monotonic()
        fake.point_pub.publish(make_point_stamped(point))
        assert fake.spin_until(lambda: all(values(fake).get('passed') or [False]), 20.0), values(fake)
        fake.spin_for(1.0)
        run = _anchor_run(fake, point, t0)
        assert low <= run <= high, f'reach_max_hold_s {hold_s}: the anchor was streamed {run} times in a row'


def test_live_parameters_and_frame_aliases(user):
    _proc, fake = user
    res = fake.set_param('workspace_max', [0.2, 0.2, 0.2])
    assert res.successful, res.reason
    t0 = time.monotonic()
    fake.point_pub.publish(make_point_stamped([0.31, 0.0, 0.15]))
    assert fake.spin_until(lambda: fake.status_after(t0, 'outside workspace'), 10.0)
    assert fake.set_param('workspace_max', [0.6, 0.45, 0.6]).successful
    bad = fake.set_param('interpolator', 'spline9')
    assert not bad.successful and 'interpolator' in bad.reason
    bad = fake.set_param('workspace_min', [0.7, 0.0, 0.0])
    assert not bad.successful and 'below' in bad.reason
    assert not fake.set_param('control_rate_hz', 50.0).successful   # read-only
    assert fake.set_param('ddim_steps', 5).successful
    bad = fake.set_param('gripper_guard', [3, 3, 3])
    assert not bad.successful and 'gripper_guard' in bad.reason
    assert fake.set_param('gripper_guard', [0, 0]).successful and fake.set_param('gripper_guard', [4, 3]).successful
    t1 = time.monotonic()
    fake.point_pub.publish(make_point_stamped([0.3, 0.0, 0.2], frame_id='map'))
    assert fake.spin_until(lambda: fake.status_after(t1, "'map'") and fake.status_after(t1, 'frame_aliases'), 10.0)
    fake.spin_for(2.0)
    assert "'map'" in values(fake).get('warnings', ''), 'the rejection left the status within 2 s'
    texts = [m for arr in fake.markers[-3:] for m in arr.markers if m.text.startswith('referring point rejected')]
    assert texts and abs(texts[-1].pose.position.x - 0.3) < 1e-9
    assert fake.set_param('frame_aliases', ['map', 'world']).successful
    point = np.array([0.27, -0.04, 0.19])
    t2 = time.monotonic()
    fake.point_pub.publish(make_point_stamped(point, frame_id='map'))
    assert fake.spin_until(lambda: fake.anchors_through(point, t2), 20.0), 'a point in map (alias) was not taken'


def test_point_after_done_is_kept_for_the_next_reset(user):
    _proc, fake = user
    assert fake.spin_until(lambda: values(fake).get('state') == 'done', 60.0), values(fake)
    point = np.array([0.25, -0.06, 0.17])
    t0 = time.monotonic()
    fake.point_pub.publish(make_point_stamped(point))
    assert fake.spin_until(lambda: 'next rev/reset' in fake.last_status()[1], 10.0), fake.last_status()
    fake.spin_for(0.5)
    assert fake.targets_since(t0) == 0
    assert fake.call(fake.reset, Trigger.Request()).success
    assert fake.spin_until(lambda: fake.anchors_through(point, t0), 20.0), 'the kept point was not used'
