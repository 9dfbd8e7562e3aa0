"""policy_node over real DDS, as a user starts it: a fresh node waits in `ready` (no targets)
until a referring point starts the episode, whose first plan goes through the point.

Only a node that has never run an episode is `ready` (after one it is `done`), so the test
starts its own node (test/helpers/policy_user.py).
"""
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from helpers.policy_user import policy_stack, values  # noqa: E402
from rev_msgs_py.geometry import make_point_stamped  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture
def fresh(tmp_path):
    with policy_stack(tmp_path) as stack:
        yield stack


def test_waits_ready_until_a_point_starts_the_episode(fresh):
    proc, fake = fresh
    assert fake.spin_until(lambda: values(fake).get('state') == 'ready', 60.0), proc.poll()
    assert 'rev/reset' in fake.last_status()[1], 'the ready status does not say how to start'
    fake.spin_for(1.0)
    assert not fake.targets, 'targets streamed before anyone started the episode'
    point = np.array([0.25, 0.05, 0.15])
    t0 = time.monotonic()
    fake.point_pub.publish(make_point_stamped(point))
    assert fake.spin_until(lambda: fake.targets_since(t0) >= 10, 20.0), 'a point in ready did not start'
    # the first targets hold the arm while the first plan (model warm-up) runs; then it arrives
    assert fake.spin_until(lambda: fake.anchors_through(point, t0), 20.0), 'the first plan missed the point'
