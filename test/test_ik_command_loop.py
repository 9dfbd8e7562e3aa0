"""ik_node's CommandLoop: cycles on its deadline grid, and with command_priority its thread runs
under SCHED_FIFO (or it says why not and runs normally)."""
import os
import threading
import time

import pytest

from rev_ros.nodes.ik_node import CommandLoop, IkNodeConfig
from rev_ros.rollout.periodic import refused_scheduling

PERIOD = 0.005


def _run_loop(priority, cycles=5):
    """(loop.scheduling, the kernel's policy of the cycling thread, cycles seen) for a short run."""
    ids, seen = [], []

    def cycle():
        if not ids:
            ids.append(threading.get_native_id())
        seen.append(time.perf_counter())

    loop = CommandLoop(cycle, PERIOD, 0.0005, priority=priority)
    end = time.monotonic() + 5.0
    while len(seen) < cycles and time.monotonic() < end:
        time.sleep(PERIOD)
    try:
        return loop.scheduling, os.sched_getscheduler(ids[0]), len(seen)
    finally:
        loop.stop()


@pytest.mark.skipif(not hasattr(os, 'sched_getscheduler'), reason='Linux scheduling calls')
def test_command_priority_makes_the_loop_thread_sched_fifo_or_says_why_not():
    # as root (CI here) the kernel grants SCHED_FIFO; elsewhere the refusal is reported
    scheduling, policy, cycles = _run_loop(20)
    assert cycles >= 5
    if scheduling == 'SCHED_FIFO 20':
        assert policy == os.SCHED_FIFO
    else:
        assert 'refused' in scheduling and policy == os.SCHED_OTHER
    scheduling, policy, _ = _run_loop(0)
    assert scheduling == 'normal' and policy == os.SCHED_OTHER
    for bad in (-1, 100):
        with pytest.raises(ValueError):
            CommandLoop(lambda: None, PERIOD, 0.0, priority=bad)


def test_a_refused_command_priority_leaves_the_loop_cycling(monkeypatch):
    def refuse(*_args):
        raise PermissionError(1, 'Operation not permitted')

    monkeypatch.setattr(os, 'sched_setscheduler', refuse, raising=False)
    scheduling, _policy, cycles = _run_loop(50)
    assert cycles >= 5
    assert scheduling == 'normal (SCHED_FIFO 50 refused: Operation not permitted)'


def test_a_refused_priority_is_warned_about_and_a_granted_or_unasked_one_is_not():
    assert refused_scheduling(50, 'normal (SCHED_FIFO 50 refused: Operation not permitted)') == (
        'asked for SCHED_FIFO 50, running normal (SCHED_FIFO 50 refused: Operation not permitted)')
    assert refused_scheduling(50, 'SCHED_FIFO 50') == ''
    assert refused_scheduling(0, 'normal') == ''
    assert 0 <= IkNodeConfig().command_priority <= 99
