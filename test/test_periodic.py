"""PeriodicThread (policy_node's target stream): ticks on a grid, skips the slots a slow tick
missed instead of bursting through them, survives an exception in a tick, stops on request."""
import time

import pytest

from rev_ros.rollout.periodic import PeriodicThread

PERIOD = 0.01


def test_a_slow_tick_is_not_followed_by_a_burst():
    times, slow_end = [], []

    def tick():
        times.append(time.monotonic())
        if len(times) == 5:
            time.sleep(10 * PERIOD)  # ten slots missed
            slow_end.append(time.monotonic())

    thread = PeriodicThread(PERIOD, tick)
    end = time.monotonic() + 5.0
    while len(times) < 15 and time.monotonic() < end:
        time.sleep(PERIOD)
    thread.stop()
    assert len(times) >= 15 and thread.late_ticks >= 1
    # after the slow tick one tick runs at once, then the grid restarts a period later: at most
    # 4 ticks in the 3 periods after it, however late the thread wakes (a catch-up burst: 10+)
    t = slow_end[0]
    assert sum(t <= x <= t + 3 * PERIOD for x in times) <= 4


def test_an_exception_is_reported_and_the_ticks_go_on():
    errors, count = [], []

    def tick():
        count.append(1)
        if len(count) == 2:
            raise RuntimeError('boom')

    thread = PeriodicThread(PERIOD, tick, on_error=errors.append)
    end = time.monotonic() + 5.0
    while len(count) < 5 and time.monotonic() < end:
        time.sleep(PERIOD)
    thread.stop()
    assert len(count) >= 5 and [str(e) for e in errors] == ['boom']
    assert not thread.alive


def test_stop_ends_the_thread_and_a_bad_period_is_refused():
    thread = PeriodicThread(PERIOD, lambda: None)
    thread.stop()
    assert not thread.alive and thread.ticks >= 0
    with pytest.raises(ValueError):
        PeriodicThread(0.0, lambda: None)
