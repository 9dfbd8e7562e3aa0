"""PeriodicThread (policy_node's target stream): ticks on a grid, skips the slots a slow tick
missed instead of bursting through them, survives an exception in a tick, stops on request."""
import os
import threading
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


def _policy_of_tick_thread(priority):
    """(scheduling text, the kernel's policy of the ticking thread) for a thread at `priority`."""
    ids = []

    def tick():
        if not ids:
            ids.append(threading.get_native_id())

    thread = PeriodicThread(PERIOD, tick, priority=priority)
    end = time.monotonic() + 5.0
    while not ids and time.monotonic() < end:
        time.sleep(PERIOD)
    try:
        return thread.scheduling, os.sched_getscheduler(ids[0])
    finally:
        thread.stop()


@pytest.mark.skipif(not hasattr(os, 'sched_getscheduler'), reason='Linux scheduling calls')
def test_priority_makes_the_thread_sched_fifo_or_says_why_not():
    # as root (CI here) the kernel grants SCHED_FIFO; elsewhere the refusal is reported
    scheduling, policy = _policy_of_tick_thread(10)
    if scheduling == 'SCHED_FIFO 10':
        assert policy == os.SCHED_FIFO
    else:
        assert 'refused' in scheduling and policy == os.SCHED_OTHER
    scheduling, policy = _policy_of_tick_thread(0)
    assert scheduling == 'normal' and policy == os.SCHED_OTHER
    for bad in (-1, 100):
        with pytest.raises(ValueError):
            PeriodicThread(PERIOD, lambda: None, priority=bad)


def test_a_refused_priority_leaves_the_thread_running_normally(monkeypatch):
    def refuse(*_args):
        raise PermissionError(1, 'Operation not permitted')

    monkeypatch.setattr(os, 'sched_setscheduler', refuse, raising=False)
    count = []
    thread = PeriodicThread(PERIOD, lambda: count.append(1), priority=50)
    end = time.monotonic() + 5.0
    while len(count) < 3 and time.monotonic() < end:
        time.sleep(PERIOD)
    thread.stop()
    assert len(count) >= 3
    assert thread.scheduling == 'normal (SCHED_FIFO 50 refused: Operation not permitted)'
