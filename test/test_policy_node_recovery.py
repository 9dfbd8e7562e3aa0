"""policy_node over real DDS, when things go wrong: a wrong-size image, a path too long or
empty, the arm side going away, the measured arm jumping (with and without ik_node's resync),
and the planner or the target stream process killed or hung (a new one takes over).

The test process plays the robot (joint states + real rendered 128x128 camera frames, as in
test_policy_node.py); the node runs with the shipped config/nodes/policy_node.yaml, taking only
128x128 images. Every test starts from helpers.policy_user.known_state (a fresh episode, no
points, ik_node there, one planner and one stream process), so none depends on another or on
their order.
"""
import os
import signal
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from helpers.policy_user import children, known_state, policy_stack, restart, values  # noqa: E402
from rev_msgs_py.geometry import make_point_stamped  # noqa: E402
from rev_msgs_py.image import numpy_to_image  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module')
def stack(tmp_path_factory):
    with policy_stack(tmp_path_factory.mktemp('policy_node'), 'camera_width:=128', 'camera_height:=128') as running:
        yield running


@pytest.fixture
def user(stack):
    known_state(*stack)
    return stack


def _tcp(q):
    from rev_ros.arm.kinematics import PiperKinematics
    return PiperKinematics().fk(q).as_vector()[:3]


def test_wrong_size_image_is_rejected(user):
    _proc, fake = user
    t0 = time.monotonic()
    fake.img_pub.publish(numpy_to_image(np.zeros((1, 1000, 3), np.uint8), 'rgb8', 'camera_color_optical_frame'))
    assert fake.spin_until(lambda: fake.status_after(t0, 'expected 128x128'), 10.0)


def test_a_long_path_is_rejected_and_the_points_stay(user):
    """A 5,000-pose path is refused by its size, unread; 17 poses by their count (max_path_points
    16). The point list in force does not change."""
    _proc, fake = user
    fake.point_pub.publish(make_point_stamped([0.27, 0.02, 0.2]))
    assert fake.spin_until(lambda: values(fake).get('referring_points') == [[0.27, 0.02, 0.2]], 10.0), values(fake)
    t0 = time.monotonic()
    fake.publish_path(np.tile([0.28, 0.05, 0.2], (5000, 1)))
    assert fake.spin_until(lambda: fake.status_after(t0, 'bytes, more than max_path_points (16) poses'), 10.0)
    t1 = time.monotonic()
    fake.publish_path(np.tile([0.28, 0.05, 0.2], (17, 1)))
    assert fake.spin_until(lambda: fake.status_after(t1, '17 poses, more than max_path_points (16)'), 10.0)
    fake.spin_for(0.5)
    assert values(fake).get('referring_points') == [[0.27, 0.02, 0.2]]


def test_an_empty_path_clears_the_points_twice_and_the_node_streams_on(user):
    """A nav_msgs/Path without poses is an empty list: it clears the points; a second one (the
    same empty list) must not crash the node either (it did, in the moving-point track)."""
    proc, fake = user
    fake.point_pub.publish(make_point_stamped(np.array([0.28, 0.05, 0.2])))
    assert fake.spin_until(lambda: values(fake).get('referring_points') not in ('', None), 10.0)
    fake.publish_path(np.zeros((0, 3)))
    assert fake.spin_until(lambda: values(fake).get('referring_points') in ('', None), 10.0), values(fake)
    fake.publish_path(np.zeros((0, 3)))
    fake.spin_for(0.5)
    assert proc.poll() is None, 'policy_node died of an empty path'
    t0 = time.monotonic()
    assert fake.spin_until(lambda: fake.targets_since(t0) >= 5, 10.0) or values(fake).get('state') == 'done'


def test_arm_side_gone_holds_and_a_jump_restarts(user):
    proc, fake = user
    fake.point_pub.publish(make_point_stamped(np.array([0.24, 0.0, 0.22])))
    fake.spin_for(1.5)
    fake.set_arm_side(False)
    assert fake.spin_until(lambda: values(fake).get('state') == 'holding_arm_side_gone', 10.0), values(fake)
    fake.spin_for(0.3)
    t0 = time.monotonic()
    fake.spin_for(1.0)
    assert fake.targets_since(t0) == 0, 'targets kept streaming with the arm side gone'
    fake.q = np.array([0.5, 1.0, -1.0, 0.0, 1.0, 0.0])  # the arm comes back elsewhere ...
    fake.spin_for(0.5)                                   # ... its joint states arrive ...
    fake.set_arm_side(True)                              # ... then the IK
    t1 = time.monotonic()
    assert fake.spin_until(lambda: fake.targets_since(t1) >= 5, 20.0), 'did not resume'
    first = fake.target_positions(t1)[0]
    assert np.linalg.norm(first - _tcp(fake.q)) < 0.03, 'resumed the old plan, not from the measured pose'
    assert proc.poll() is None


def test_a_jump_of_the_measured_arm_restarts_from_the_measured_pose(user):
    _proc, fake = user
    fake.point_pub.publish(make_point_stamped([0.3, 0.05, 0.2]))
    assert fake.spin_until(lambda: values(fake).get('state') == 'running', 10.0)
    fake.spin_for(1.0)
    fake.q = np.array([-0.4, 1.0, -1.0, 0.0, 1.0, 0.0])  # teleported, as /sim/reset does
    tcp = _tcp(fake.q)
    t0 = time.monotonic()

    def near_new_pose():
        xyz = fake.target_positions(t0)
        return len(xyz) > 0 and np.linalg.norm(xyz[-1] - tcp) < 0.03
    # no targets at first (the fake ik_node never reports 'resyncing', so the hold lasts its 1 s) ...
    assert fake.spin_until(lambda: values(fake).get('state') == 'holding_arm_jumped', 5.0), values(fake)
    # ... then the episode restarts from where the arm now is
    assert fake.spin_until(lambda: values(fake).get('state') == 'running' and near_new_pose(), 20.0), \
        'the policy kept its old plan after the arm jumped'


def test_a_point_while_ik_node_resyncs_is_planned_during_the_hold(user):
    """After a jump (a /sim/reset under a live stream) no target goes out until ik_node has ramped
    its command to the measured joints. A point published meanwhile gets its plan (rev/anchors)
    during that hold, not once it is over, and the stream resumes from the measured pose. The
    test plays ik_node's 'resyncing' for as long as it likes, so nothing here is a race."""
    _proc, fake = user
    fake.spin_for(0.5)
    word = ['holding']  # what the played ik_node says, every 0.1 s
    timer = fake.node.create_timer(0.1, lambda: fake.say_ik(word[0]))
    try:
        fake.q = np.array([0.4, 1.0, -1.0, 0.0, 1.0, 0.0])  # teleported, as /sim/reset does
        assert fake.spin_until(lambda: values(fake).get('state') == 'holding_arm_jumped', 5.0), values(fake)
        word[0] = 'resyncing'  # ik_node ramps its command to the measured joints
        assert fake.spin_until(lambda: values(fake).get('state') == 'holding_arm_resyncing', 5.0), values(fake)
        t0 = time.monotonic()
        point = np.array([0.26, 0.08, 0.24])
        fake.point_pub.publish(make_point_stamped(point))
        assert fake.spin_until(lambda: fake.anchors_through(point, t0), 4.0), \
            'the plan for a point published during the resync waited for the hold to end'
        assert fake.targets_since(t0) == 0 and values(fake).get('state') == 'holding_arm_resyncing'
        word[0] = 'holding'  # ik_node's ramp is over
        t1 = time.monotonic()
        assert fake.spin_until(lambda: fake.targets_since(t1) >= 5, 10.0), 'the stream did not resume'
    finally:
        fake.node.destroy_timer(timer)
    assert np.linalg.norm(fake.target_positions(t1)[0] - _tcp(fake.q)) < 0.03, 'resumed from the old pose'


def test_a_killed_planner_process_is_replaced_and_steering_goes_on(user):
    proc, fake = user
    planners = children(proc.pid)
    assert len(planners) == 1, planners
    os.kill(planners[0], signal.SIGKILL)
    t_kill = time.monotonic()
    # the status says so once the new child is up (the episode restarts from the measured pose)
    assert fake.spin_until(lambda: fake.status_after(t_kill, 'planner process died and was replaced'), 60.0), \
        ([st[1] for st in fake.statuses[-5:]], open(proc.log_path).read()[-3000:])
    assert len(children(proc.pid)) == 1 and children(proc.pid) != planners
    assert proc.poll() is None
    point = np.array([0.22, -0.08, 0.25])
    restart(fake)
    t0 = time.monotonic()
    fake.point_pub.publish(make_point_stamped(point))
    assert fake.spin_until(lambda: fake.anchors_through(point, t0), 30.0), 'the new planner did not steer'


def test_a_killed_stream_process_is_replaced_and_the_targets_go_on(user):
    proc, fake = user
    fake.point_pub.publish(make_point_stamped([0.3, 0.08, 0.2]))
    streams = children(proc.pid, b'stream_process')
    assert len(streams) == 1, streams
    os.kill(streams[0], signal.SIGKILL)
    t_kill = time.monotonic()
    assert fake.spin_until(lambda: fake.status_after(t_kill, 'target stream process died and was replaced'), 30.0), \
        ([st[1] for st in fake.statuses[-5:]], open(proc.log_path).read()[-3000:])
    t1 = time.monotonic()
    restart(fake)
    assert fake.spin_until(lambda: fake.targets_since(t1) >= 10, 20.0), 'no targets from the new stream process'
    assert len(children(proc.pid, b'stream_process')) == 1 and proc.poll() is None


def test_a_hung_stream_process_is_killed_and_replaced(user):
    proc, fake = user
    fake.point_pub.publish(make_point_stamped([0.26, -0.05, 0.22]))
    assert fake.spin_until(lambda: fake.targets_since(time.monotonic() - 0.2) >= 3, 20.0)
    streams = children(proc.pid, b'stream_process')
    assert len(streams) == 1, streams
    log_before = len(open(proc.log_path).read())
    os.kill(streams[0], signal.SIGSTOP)  # hung: alive, but it neither reads nor publishes
    t_stop = time.monotonic()

    def replaced():
        now = children(proc.pid, b'stream_process')
        return len(now) == 1 and now != streams
    try:  # the new child is looked for (a replacement's warning may be on the status already)
        assert fake.spin_until(replaced, 30.0), open(proc.log_path).read()[-3000:]
    finally:
        try:
            os.kill(streams[0], signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert time.monotonic() - t_stop > 0.9, 'replaced before it had been silent for 1 s'
    assert 'reported nothing for 1.0 s: killing it' in open(proc.log_path).read()[log_before:]
    t1 = time.monotonic()
    restart(fake)
    assert fake.spin_until(lambda: fake.targets_since(t1) >= 10, 20.0), 'no targets after the hung stream process'
    assert proc.poll() is None
