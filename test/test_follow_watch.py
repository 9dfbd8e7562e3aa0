"""FollowWatch: far and still for after_s -> True once; moving or close -> never."""
import numpy as np

from rev_ros.arm.follow_watch import FollowWatch

CMD = np.zeros(6)


def _far(dq=0.0):
    return np.array([0.2 + dq, 0, 0, 0, 0, 0])


def test_far_and_still_for_after_s_fires_once_then_restarts():
    watch = FollowWatch(far_rad=0.1, still_rad=0.01, after_s=1.0)
    fired = [watch.check(_far(), CMD, 0.01 * k) for k in range(202)]
    assert fired.index(True) == 100 and sum(fired) == 2  # at 1.0 s, and 1 s after it restarted


def test_an_arm_that_moves_restarts_the_clock():
    watch = FollowWatch(far_rad=0.1, still_rad=0.01, after_s=1.0)
    assert not any(watch.check(_far(0.02 * k), CMD, 0.1 * k) for k in range(50))


def test_close_to_the_command_never_fires_and_resets_the_window():
    watch = FollowWatch(far_rad=0.1, still_rad=0.01, after_s=1.0)
    states = [_far()] * 90 + [np.full(6, 0.05)] + [_far()] * 90
    assert not any(watch.check(q, CMD, 0.01 * k) for k, q in enumerate(states))
