"""policy_node over real DDS, as a user drives it (issues 11, 12, 13): the ready state, a point
that starts the episode, several points in order, a moving point, a new point spliced in
without a jump, live parameters over the SetParameters service, frame aliases and rejections
shown as markers, wrong-size images, the arm side going away, a jump of the arm, and the
planner process killed (a new one takes over).

The test process plays the robot (joint states + real rendered camera frames, as in
test_policy_node.py); the node runs with the shipped config/nodes/policy_node.yaml.
"""
import ast
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from helpers.processes import stop_processes  # noqa: E402
from rev_msgs_py import qos, topics  # noqa: E402
from rev_msgs_py.geometry import make_point_stamped, pose7_to_pose_stamped  # noqa: E402
from rev_msgs_py.image import numpy_to_image  # noqa: E402
from rev_ros.arm import robot  # noqa: E402
from rev_ros.paths import checkpoint_path, config_path  # noqa: E402
from test_policy_node import FakeRobot  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CHECKPOINT = checkpoint_path('pick_place')


class User(FakeRobot):
    """FakeRobot plus what a user touches: anchors, markers, a path, reset, parameters."""

    def __init__(self):
        super().__init__()
        self.q = np.asarray(robot.HOME_Q, dtype=float)
        self.anchors = []
        self.markers = []
        self.node.create_subscription(Path, topics.ANCHORS, lambda m: self.anchors.append((time.monotonic(), m)),
                                      qos.LATCHED)
        self.node.create_subscription(MarkerArray, topics.MARKERS, lambda m: self.markers.append(m), qos.LATCHED)
        self.path_pub = self.node.create_publisher(Path, 'referring_path', qos.COMMANDS)
        self.bad_img_pub = self.img_pub
        self.reset = self.node.create_client(Trigger, topics.POLICY_RESET)
        self.set_params = self.node.create_client(SetParameters, '/policy_node/set_parameters')

    def _publish_joints(self):
        from rev_msgs_py.joint_state import build_joint_state
        names = list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT]
        self.js_pub.publish(build_joint_state(names, list(self.q) + [0.08]))

    def call(self, client, request, timeout=20.0):
        assert client.wait_for_service(timeout_sec=timeout), f'{client.srv_name} not available'
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout), f'{client.srv_name} did not answer'
        return future.result()

    def set_param(self, name, value):
        if isinstance(value, str):
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        elif isinstance(value, float):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        elif isinstance(value, list) and value and isinstance(value[0], str):
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY, string_array_value=value)
        elif isinstance(value, list) and value and all(isinstance(v, int) for v in value):
            pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY, integer_array_value=value)
        elif isinstance(value, list):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=[float(v) for v in value])
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=int(value))
        result = self.call(self.set_params, SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
        return result.results[0]

    def last_status(self):
        return self.statuses[-1] if self.statuses else (0.0, '', {})

    def anchors_through(self, point, since, tol=1e-3):
        for t, msg in self.anchors:
            if t >= since:
                xyz = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses])
                if np.min(np.linalg.norm(xyz - point, axis=1)) < tol:
                    return True
        return False

    def publish_path(self, points, frame='base_link'):
        msg = Path()
        msg.header.frame_id = frame
        msg.poses = [pose7_to_pose_stamped(np.concatenate([p, [0, 0, 0, 1]]), frame) for p in points]
        self.path_pub.publish(msg)

    def target_positions(self, since):
        return np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                         for t, m in self.targets if t >= since])


@pytest.fixture(scope='module')
def user(tmp_path_factory):
    # the node's output goes to a file: an unread pipe fills up (64 KiB) over the module's tests
    # and then blocks every write, the planner's "starting a new one" line of test_10 included
    log = open(tmp_path_factory.mktemp('policy_node') / 'policy_node.log', 'w')
    proc = subprocess.Popen([sys.executable, '-m', 'rev_ros.nodes.policy_node', '--ros-args',
                             '--params-file', str(config_path('nodes', 'policy_node.yaml')),
                             '-p', f'checkpoint:={CHECKPOINT}'],
                            stdout=log, stderr=subprocess.STDOUT, text=True)
    proc.log_path = log.name
    rclpy.init()
    fake = User()
    yield proc, fake
    fake.node.destroy_node()
    rclpy.try_shutdown()
    stop_processes(proc)
    log.close()


def _values(fake):
    values = dict(fake.last_status()[2])
    for key in ('ks', 'passed', 'referring_point', 'referring_points', 'k'):
        try:
            values[key] = ast.literal_eval(values[key])
        except (KeyError, ValueError, SyntaxError):
            pass
    return values


def _restart(fake):
    """Start a fresh episode (the fake arm does not move, so episodes end after ~5 s)."""
    assert fake.call(fake.reset, Trigger.Request()).success
    fake.spin_for(0.3)


def test_1_waits_ready_until_a_point_starts_the_episode(user):
    proc, fake = user
    assert fake.spin_until(lambda: _values(fake).get('state') == 'ready', 60.0), proc.poll()
    assert 'rev/reset' in fake.last_status()[1], 'the ready status does not say how to start'
    fake.spin_for(1.0)
    assert not fake.targets, 'targets streamed before anyone started the episode'
    point = np.array([0.25, 0.05, 0.15])
    t0 = time.monotonic()
    fake.point_pub.publish(make_point_stamped(point))
    assert fake.spin_until(lambda: fake.targets_since(t0) >= 10, 20.0), 'a point in ready did not start'
    # the first targets hold the arm while the first plan (model warm-up) runs; then it arrives
    assert fake.spin_until(lambda: fake.anchors_through(point, t0), 20.0), 'the first plan missed the point'


def test_2_new_point_is_spliced_in_without_a_jump(user):
    _proc, fake = user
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
    replan_ms = float(_values(fake).get('last_replan_ms', 0.0))  # the re-plan's time, in the status
    assert 0.0 < replan_ms < 1000.0 * (time.monotonic() - t1), replan_ms


def _jumps(steps, floor_m: float = 0.03, cap_m: float = 0.06) -> list:
    """Steps (m, between consecutive targets) that are jumps: above floor_m and more than twice
    both neighbours (a discontinuity, not a fast stretch of a plan), or above cap_m at all.

    A plain 3 cm bound failed in CI on smooth ramps: the fake arm of this module never moves,
    so a plan lifts 21 cm in 8 targets (2.7 cm each, not a referring segment, so not time-
    scaled), and blended into a static old continuation with the smoothstep it peaks at 1.66x
    that speed (steps 1.8, 2.9, 3.8, 4.4, 4.2, 3.4 cm; 2026-12-18, logged in the stream process)."""
    s = np.asarray(steps, float)
    out = []
    for i, step in enumerate(s):
        neighbours = [s[j] for j in (i - 1, i + 1) if 0 <= j < len(s)]
        if step > cap_m or (step > floor_m and all(step > 2.0 * n for n in neighbours)):
            out.append((i, round(float(step), 4)))
    return out


def test_3_path_points_get_increasing_slots(user):
    _proc, fake = user
    points = np.array([[0.28, 0.08, 0.22], [0.30, -0.08, 0.16]])
    _restart(fake)
    t0, n0 = time.monotonic(), len(fake.markers)
    fake.publish_path(points)

    def both():
        ks = _values(fake).get('ks')
        return isinstance(ks, list) and len(ks) == 2 and all(isinstance(k, int) for k in ks)
    assert fake.spin_until(both, 20.0), f'no two slots: {_values(fake)}'
    ks = _values(fake)['ks']
    assert ks[0] < ks[1]
    assert fake.spin_until(lambda: all(fake.anchors_through(p, t0) for p in points), 10.0)
    def labelled():  # the marker arrays since the path, as their text labels
        return [[m.text for m in arr.markers if m.text] for arr in fake.markers[n0:]]

    def both_labelled():  # one array shows both points with their slots (it may arrive after the anchors)
        return any(any(f'1: k = {ks[0]}' in t for t in texts) and any(f'2: k = {ks[1]}' in t for t in texts)
                   for texts in labelled())
    assert fake.spin_until(both_labelled, 10.0), labelled()[-3:]


def test_4_moving_point_keeps_its_slot(user):
    _proc, fake = user
    point = np.array([0.26, 0.12, 0.2])
    _restart(fake)
    fake.point_pub.publish(make_point_stamped(point))
    assert fake.spin_until(lambda: _values(fake).get('k') not in ('', None)
                           and _values(fake).get('referring_point') == np.round(point, 4).tolist(), 20.0)
    k = _values(fake)['k']
    for step in range(1, 200):   # a burst: 200 moves of 0.1 mm, far faster than the policy steps
        fake.point_pub.publish(make_point_stamped(point + [0.0, -0.0001 * step, 0.0]))
    t0 = time.monotonic()
    fake.spin_for(1.5)
    assert fake.targets_since(t0) >= 30, 'a burst of moving points slowed the stream'
    assert _values(fake)['k'] == k or all(_values(fake)['passed'])


def _longest_run(flags) -> int:
    best = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


def test_4b_the_targets_at_a_moving_points_anchor_follow_it(user):
    """A point moving at 5 cm/s, published as a tracker would (every spin, with its position
    at that instant): around its anchor the streamed targets are where the point is one servo
    lag (point_lead_s) later, for the anchor target and its dwell (5 in a row within 2 mm).
    Planned targets cannot do that: a held anchor is one pose while the point moves 1.7 mm per
    target, so at most 3 of them are within 2 mm."""
    _proc, fake = user
    start, v, lead = np.array([0.30, 0.15, 0.22]), np.array([0.0, -0.05, 0.0]), 0.1
    _restart(fake)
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


def _anchor_run(fake, point, since) -> int:
    """The longest run of streamed targets within 1 mm of `point` since `since`."""
    got = fake.target_positions(since)
    return _longest_run(np.linalg.norm(got - point, axis=1) < 1e-3) if len(got) else 0


def test_4c_a_referring_anchor_waits_for_the_arm_up_to_reach_max_hold_s(user):
    """The fake arm never moves, so it never reaches the point: the anchor target is streamed
    for its dwell and then again for reach_max_hold_s (0.6 s, 18 targets at 30 Hz); with the
    wait switched off live (0 s) only the anchor and its 4 dwell targets hold it."""
    _proc, fake = user
    point = np.array([0.28, 0.08, 0.22])
    try:
        for hold_s, low, high in ((0.6, 5 + 15, 5 + 21), (0.0, 5, 5)):
            assert fake.set_param('reach_max_hold_s', hold_s).successful
            _restart(fake)
            t0 = time.monotonic()
            fake.point_pub.publish(make_point_stamped(point))
            assert fake.spin_until(lambda: all(_values(fake).get('passed') or [False]), 20.0), _values(fake)
            fake.spin_for(1.0)
            run = _anchor_run(fake, point, t0)
            assert low <= run <= high, f'reach_max_hold_s {hold_s}: the anchor was streamed {run} times in a row'
    finally:
        fake.set_param('reach_max_hold_s', 0.6)


def test_5_live_parameters_and_frame_aliases(user):
    _proc, fake = user
    _restart(fake)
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
    assert "'map'" in _values(fake).get('warnings', ''), 'the rejection left the status within 2 s'
    texts = [m for arr in fake.markers[-3:] for m in arr.markers if m.text.startswith('referring point rejected')]
    assert texts and abs(texts[-1].pose.position.x - 0.3) < 1e-9
    assert fake.set_param('frame_aliases', ['map', 'world']).successful
    point = np.array([0.27, -0.04, 0.19])
    t2 = time.monotonic()
    fake.point_pub.publish(make_point_stamped(point, frame_id='map'))
    assert fake.spin_until(lambda: fake.anchors_through(point, t2), 20.0), 'a point in map (alias) was not taken'


def test_6_wrong_size_image_is_rejected(user):
    _proc, fake = user
    t0 = time.monotonic()
    fake.img_pub.publish(numpy_to_image(np.zeros((1, 1000, 3), np.uint8), 'rgb8', 'camera_color_optical_frame'))
    assert fake.spin_until(lambda: fake.status_after(t0, 'expected 128x128'), 10.0)


def test_6_a_long_path_is_rejected_and_the_points_stay(user):
    """A 5,000-pose path is refused by its size, unread; 17 poses by their count (max_path_points
    16). The point list in force does not change."""
    _proc, fake = user
    before = _values(fake).get('referring_points')
    t0 = time.monotonic()
    fake.publish_path(np.tile([0.28, 0.05, 0.2], (5000, 1)))
    assert fake.spin_until(lambda: fake.status_after(t0, 'bytes, more than max_path_points (16) poses'), 10.0)
    t1 = time.monotonic()
    fake.publish_path(np.tile([0.28, 0.05, 0.2], (17, 1)))
    assert fake.spin_until(lambda: fake.status_after(t1, '17 poses, more than max_path_points (16)'), 10.0)
    fake.spin_for(0.5)
    assert _values(fake).get('referring_points') == before


def test_6_an_empty_path_clears_the_points_twice_and_the_node_streams_on(user):
    """A nav_msgs/Path without poses is an empty list: it clears the points; a second one (the
    same empty list) must not crash the node either (it did, in the moving-point track)."""
    proc, fake = user
    _restart(fake)
    fake.point_pub.publish(make_point_stamped(np.array([0.28, 0.05, 0.2])))
    assert fake.spin_until(lambda: _values(fake).get('referring_points') not in ('', None), 10.0)
    fake.publish_path(np.zeros((0, 3)))
    assert fake.spin_until(lambda: _values(fake).get('referring_points') in ('', None), 10.0), _values(fake)
    fake.publish_path(np.zeros((0, 3)))
    fake.spin_for(0.5)
    assert proc.poll() is None, 'policy_node died of an empty path'
    t0 = time.monotonic()
    assert fake.spin_until(lambda: fake.targets_since(t0) >= 5, 10.0) or _values(fake).get('state') == 'done'


def test_7_arm_side_gone_holds_and_a_jump_restarts(user):
    proc, fake = user
    point = np.array([0.24, 0.0, 0.22])
    _restart(fake)
    fake.point_pub.publish(make_point_stamped(point))
    fake.spin_for(0.5)
    ik_pub = fake.node.create_publisher(DiagnosticStatus, topics.IK_STATUS, qos.LATCHED)
    fake.spin_for(1.0)
    fake.node.destroy_publisher(ik_pub)
    assert fake.spin_until(lambda: _values(fake).get('state') == 'holding_arm_side_gone', 10.0), _values(fake)
    fake.spin_for(0.3)
    t0 = time.monotonic()
    fake.spin_for(1.0)
    assert fake.targets_since(t0) == 0, 'targets kept streaming with the arm side gone'
    fake.q = np.array([0.5, 1.0, -1.0, 0.0, 1.0, 0.0])  # the arm comes back elsewhere ...
    fake.spin_for(0.5)                                   # ... its joint states arrive ...
    ik_pub = fake.node.create_publisher(DiagnosticStatus, topics.IK_STATUS, qos.LATCHED)  # ... then the IK
    t1 = time.monotonic()
    assert fake.spin_until(lambda: fake.targets_since(t1) >= 5, 20.0), 'did not resume'
    from rev_ros.arm.kinematics import PiperKinematics
    tcp = PiperKinematics().fk(fake.q).as_vector()[:3]
    first = fake.target_positions(t1)[0]
    assert np.linalg.norm(first - tcp) < 0.03, 'resumed the old plan instead of restarting from the measured pose'
    assert proc.poll() is None


def test_8_point_after_done_is_kept_for_the_next_reset(user):
    _proc, fake = user
    assert fake.spin_until(lambda: _values(fake).get('state') == 'done', 60.0), _values(fake)
    point = np.array([0.25, -0.06, 0.17])
    t0 = time.monotonic()
    fake.point_pub.publish(make_point_stamped(point))
    assert fake.spin_until(lambda: 'next rev/reset' in fake.last_status()[1], 10.0), fake.last_status()
    fake.spin_for(0.5)
    assert fake.targets_since(t0) == 0
    assert fake.call(fake.reset, Trigger.Request()).success
    assert fake.spin_until(lambda: fake.anchors_through(point, t0), 20.0), 'the kept point was not used'


def test_9_a_jump_of_the_measured_arm_restarts_from_the_measured_pose(user):
    _proc, fake = user
    fake.q = np.asarray(robot.HOME_Q, dtype=float)
    _restart(fake)
    fake.point_pub.publish(make_point_stamped([0.3, 0.05, 0.2]))
    assert fake.spin_until(lambda: _values(fake).get('state') == 'running', 10.0)
    fake.spin_for(1.0)
    fake.q = np.array([-0.4, 1.0, -1.0, 0.0, 1.0, 0.0])  # teleported, as /sim/reset does
    from rev_ros.arm.kinematics import PiperKinematics
    tcp = PiperKinematics().fk(fake.q).as_vector()[:3]
    t0 = time.monotonic()

    def near_new_pose():
        xyz = fake.target_positions(t0)
        return len(xyz) > 0 and np.linalg.norm(xyz[-1] - tcp) < 0.03
    # no targets at first (the fake ik_node never reports 'resyncing', so the hold lasts its 1 s) ...
    assert fake.spin_until(lambda: _values(fake).get('state') == 'holding_arm_jumped', 5.0), _values(fake)
    # ... then the episode restarts from where the arm now is
    assert fake.spin_until(lambda: _values(fake).get('state') == 'running' and near_new_pose(), 20.0), \
        'the policy kept its old plan after the arm jumped'



def test_9b_a_point_while_ik_node_resyncs_is_planned_during_the_hold(user):
    """After a jump (a /sim/reset under a live stream) no target goes out until ik_node has ramped
    its command to the measured joints. A point published meanwhile gets its plan (rev/anchors)
    during that hold, not once it is over, and the stream resumes from the measured pose. The
    test plays ik_node's 'resyncing' for as long as it likes, so nothing here is a race."""
    from rev_msgs_py.status import make_status
    from rev_ros.arm.kinematics import PiperKinematics
    _proc, fake = user
    fake.q = np.asarray(robot.HOME_Q, dtype=float)
    _restart(fake)
    assert fake.spin_until(lambda: _values(fake).get('state') == 'running', 10.0), _values(fake)
    fake.spin_for(0.5)
    ik_pub = fake.node.create_publisher(DiagnosticStatus, topics.IK_STATUS, qos.LATCHED)
    word = [None]  # what the played ik_node says, every 0.1 s (None: nothing yet)
    timer = fake.node.create_timer(0.1, lambda: word[0] and ik_pub.publish(
        make_status('ik_node', 'warn', word[0], {'status': word[0]})))
    try:
        fake.q = np.array([0.4, 1.0, -1.0, 0.0, 1.0, 0.0])  # teleported, as /sim/reset does
        assert fake.spin_until(lambda: _values(fake).get('state') == 'holding_arm_jumped', 5.0), _values(fake)
        word[0] = 'resyncing'  # ik_node ramps its command to the measured joints
        assert fake.spin_until(lambda: _values(fake).get('state') == 'holding_arm_resyncing', 5.0), _values(fake)
        t0 = time.monotonic()
        point = np.array([0.26, 0.08, 0.24])
        fake.point_pub.publish(make_point_stamped(point))
        assert fake.spin_until(lambda: fake.anchors_through(point, t0), 4.0), \
            'the plan for a point published during the resync waited for the hold to end'
        assert fake.targets_since(t0) == 0 and _values(fake).get('state') == 'holding_arm_resyncing'
        word[0] = 'holding'  # ik_node's ramp is over
        t1 = time.monotonic()
        assert fake.spin_until(lambda: fake.targets_since(t1) >= 5, 10.0), 'the stream did not resume'
    finally:  # the publisher stays ('holding' latched): without one ik_node is gone for the later tests
        word[0] = 'holding'
        fake.spin_for(0.2)
        fake.node.destroy_timer(timer)
    tcp = PiperKinematics().fk(fake.q).as_vector()[:3]
    assert np.linalg.norm(fake.target_positions(t1)[0] - tcp) < 0.03, 'resumed from the old pose'


def _planner_children(pid, module=b'planner_process'):
    """Pids of the planner (or `module`) processes whose parent is `pid`."""
    found = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            ppid = int(open(f'/proc/{entry}/stat').read().rsplit(')', 1)[1].split()[1])
            cmd = open(f'/proc/{entry}/cmdline', 'rb').read()
        except (OSError, ValueError, IndexError):
            continue
        if ppid == pid and module in cmd:
            found.append(int(entry))
    return found


def test_10_a_killed_planner_process_is_replaced_and_steering_goes_on(user):
    proc, fake = user
    assert fake.spin_until(lambda: _values(fake).get('state') in ('ready', 'running', 'done'), 60.0), _values(fake)
    _restart(fake)
    children = _planner_children(proc.pid)
    assert len(children) == 1, children
    os.kill(children[0], signal.SIGKILL)
    t_kill = time.monotonic()
    # the status says so once the new child is up (the episode restarts from the measured pose)
    assert fake.spin_until(lambda: fake.status_after(t_kill, 'planner process died and was replaced'), 60.0), \
        ([st[1] for st in fake.statuses[-5:]], open(proc.log_path).read()[-3000:])
    assert len(_planner_children(proc.pid)) == 1 and _planner_children(proc.pid) != children
    assert proc.poll() is None
    point = np.array([0.22, -0.08, 0.25])  # far from test_9's point: a new one, not a moved one
    _restart(fake)
    t0 = time.monotonic()
    fake.point_pub.publish(make_point_stamped(point))
    assert fake.spin_until(lambda: fake.anchors_through(point, t0), 30.0), 'the new planner did not steer'


def test_11_a_killed_stream_process_is_replaced_and_the_targets_go_on(user):
    proc, fake = user
    _restart(fake)
    fake.point_pub.publish(make_point_stamped([0.3, 0.08, 0.2]))
    children = _planner_children(proc.pid, b'stream_process')
    assert len(children) == 1, children
    os.kill(children[0], signal.SIGKILL)
    t_kill = time.monotonic()
    assert fake.spin_until(lambda: fake.status_after(t_kill, 'target stream process died and was replaced'), 30.0), \
        ([st[1] for st in fake.statuses[-5:]], open(proc.log_path).read()[-3000:])
    t1 = time.monotonic()
    _restart(fake)
    assert fake.spin_until(lambda: fake.targets_since(t1) >= 10, 20.0), 'no targets from the new stream process'
    assert len(_planner_children(proc.pid, b'stream_process')) == 1 and proc.poll() is None


def test_12_a_hung_stream_process_is_killed_and_replaced(user):
    proc, fake = user
    _restart(fake)
    fake.point_pub.publish(make_point_stamped([0.26, -0.05, 0.22]))
    assert fake.spin_until(lambda: fake.targets_since(time.monotonic() - 0.2) >= 3, 20.0)
    children = _planner_children(proc.pid, b'stream_process')
    assert len(children) == 1, children
    os.kill(children[0], signal.SIGSTOP)  # hung: alive, but it neither reads nor publishes
    t_stop = time.monotonic()

    def replaced():
        now = _planner_children(proc.pid, b'stream_process')
        return len(now) == 1 and now != children
    try:  # (test_11's warning may still be on the status: the new child is looked for instead)
        assert fake.spin_until(replaced, 30.0), open(proc.log_path).read()[-3000:]
    finally:
        try:
            os.kill(children[0], signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert time.monotonic() - t_stop > 0.9, 'replaced before it had been silent for 1 s'
    assert 'reported nothing for 1.0 s: killing it' in open(proc.log_path).read()
    t1 = time.monotonic()
    _restart(fake)
    assert fake.spin_until(lambda: fake.targets_since(t1) >= 10, 20.0), 'no targets after the hung stream process'
    assert proc.poll() is None
