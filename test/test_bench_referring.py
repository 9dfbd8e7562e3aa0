"""rev bench referring counts stale stops, not status reports, and --probe-priority puts the
probe's threads under SCHED_FIFO."""
import subprocess
import sys

from rev_ros.bench.referring import _probe_threads_fifo, stale_stop_times


def test_a_stale_stop_is_counted_once_however_long_it_holds():
    codes = [(0.0, 'ok'), (0.1, 'stale_target_stopping'), (0.2, 'stale_target_stopping'), (0.3, 'holding'),
             (0.4, 'holding'), (0.5, 'ok'), (0.6, 'stale_target_stopping'), (0.7, 'ok')]
    assert stale_stop_times(codes) == [0.1, 0.6]
    assert stale_stop_times([(0.0, 'holding'), (0.1, 'ok')]) == []


def test_probe_priority_puts_every_thread_of_the_probe_under_sched_fifo():
    """In a child process (the test process keeps its scheduling): threads started before the
    call are under SCHED_FIFO after it, or the refusal is said."""
    code = ('import os, threading, time\n'
            'from rev_ros.bench.referring import _probe_threads_fifo\n'
            'stop = threading.Event()\n'
            'threading.Thread(target=stop.wait, daemon=True).start()\n'
            'said = _probe_threads_fifo(7)\n'
            'policies = {os.sched_getscheduler(int(t)) for t in os.listdir("/proc/self/task")}\n'
            'print(said, len(os.listdir("/proc/self/task")), policies == {os.SCHED_FIFO})\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60).stdout.split()
    if out[0] == 'normal':  # no permission here: the refusal is reported, nothing changed
        assert 'refused' in ' '.join(out)
    else:
        assert out[:2] == ['SCHED_FIFO', '7'] and int(out[2]) >= 2 and out[3] == 'True', out
    assert _probe_threads_fifo(0) == 'normal'


def test_approach_timing_says_when_the_anchor_was_commanded_and_when_the_arm_came_closest():
    """A tcp that passes the point 0.4 s after its anchor target was streamed, 10 cm behind it."""
    import numpy as np
    from rev_ros.bench.referring import _approach_timing
    point = np.array([0.3, 0.0, 0.2])
    targets = [(1.0 + 0.1 * n, point + [0.01 * (n - 5), 0, 0] if n < 5 else point) for n in range(8)]
    tcp = [(1.0 + 0.05 * n, point + [0.025 * (n - 18), 0, 0]) for n in range(30)]
    out = _approach_timing(targets, tcp, point, t_pub=0.9)
    assert abs(out['anchor_streamed_s'] - 0.6) < 1e-9 and abs(out['anchor_held_s'] - 0.2) < 1e-9
    assert abs(out['tcp_closest_s'] - 1.0) < 1e-9
    assert abs(out['lag_at_anchor_cm'] - 20.0) < 1e-6
    assert abs(out['tcp_speed_at_closest_mps'] - 0.5) < 1e-9
    assert _approach_timing([], tcp[:1], point, 0.0)['tcp_closest_s'] is None
