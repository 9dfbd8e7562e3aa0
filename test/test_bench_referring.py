"""rev bench referring counts stale stops, not status reports, and --probe-priority puts the
probe's threads under SCHED_FIFO; its reset procedure over DDS."""
import json
import subprocess
import sys

import pytest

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


def test_the_reaction_is_split_at_policy_nodes_stamp_and_the_middlewares_receipt():
    """The first anchors through the point (not the one before, which misses it) arrive 80 ms
    after the publish: stamped by policy_node 50 ms after it, received by the middleware 60 ms
    after it, so the probe's executor took the last 20 ms."""
    import types

    import numpy as np
    from rev_ros.bench.referring import _measure_point
    point = np.array([0.3, 0.0, 0.2])
    probe = types.SimpleNamespace(
        anchors=[(10.03, np.array([[0.1, 0.0, 0.2]])), (10.08, np.array([[0.0, 0.0, 0.1], point]))],
        anchor_times=[(100.02, 100.025), (100.05, 100.06)],
        targets=[(10.0 + 0.033 * n, point) for n in range(10)], target_stamps=[100.0 + 0.033 * n for n in range(10)],
        target_received=[100.0 + 0.033 * n for n in range(10)], tcp=[(10.2, point)], ik=[], ik_codes=[])
    out = _measure_point(probe, point, 10.0, 11.0, t_pub_wall=100.0)
    assert abs(out['anchors_ms'] - 80.0) < 1e-6
    assert abs(out['anchors_stamped_ms'] - 50.0) < 1e-6 and abs(out['anchors_received_ms'] - 60.0) < 1e-6
    assert _measure_point(probe, point, 10.0, 11.0)['anchors_stamped_ms'] is None


def test_the_closest_approach_is_taken_between_the_tcp_samples():
    """A tcp sampled every 3 mm along x passes 2 mm above the point half-way between two
    samples: 2 mm, not the 2.5 mm of the nearest sample."""
    import numpy as np
    from rev_ros.bench.referring import closest_on_path
    point = np.array([0.3, 0.0, 0.2])
    path = [point + [0.003 * n - 0.0285, 0.0, 0.002] for n in range(20)]  # samples at x = p - 1.5 mm, p + 1.5 mm
    assert abs(closest_on_path(path, point) - 0.002) < 1e-9
    assert abs(min(np.linalg.norm(np.array(path) - point, axis=1)) - 0.0025) < 1e-9
    assert abs(closest_on_path(path[:1], point) - np.linalg.norm(path[0] - point)) < 1e-12
    assert abs(closest_on_path(path[:2], point) - np.linalg.norm(path[1] - point)) < 1e-12  # beyond the end


def test_ik_nodes_stale_reports_are_collected_from_its_log(tmp_path):
    from rev_ros.bench.referring import stale_reports
    log = tmp_path / 'ik_node.log'
    log.write_text('[INFO] [1.0] [ik_node]: servoing\n'
                   '[INFO] [2.0] [ik_node]: targets again after a stale stop: none arrived for 0.31 s; '
                   'the first one back was stamped 290 ms before it arrived\n')
    assert stale_reports(log) == ['targets again after a stale stop: none arrived for 0.31 s; '
                                  'the first one back was stamped 290 ms before it arrived']
    assert stale_reports(tmp_path / 'missing.log') == []


def test_a_point_published_while_the_stream_is_held_counts_its_gaps_from_the_resume():
    """A reset's hold: the stream stopped 0.4 s before the publish (ik_node's stale stop of the
    reset came 0.2 s later) and resumes 0.3 s after it; then it has one 80 ms gap. Held, the
    point says when the stream came back, and counts that gap, not the hold, nor the reset's
    stale stop; not held (the mid-episode reading), the hold is the gap."""
    import types

    import numpy as np
    from rev_ros.bench.referring import _measure_point
    point = np.array([0.3, 0.0, 0.2])
    times = [9.2 + 0.033 * n for n in range(13)] + [10.3 + 0.033 * n for n in range(10)]
    times += [times[-1] + 0.08 + 0.033 * n for n in range(10)]
    probe = types.SimpleNamespace(
        anchors=[(10.05, np.array([[0.1, 0.0, 0.2], point]))], anchor_times=[(100.05, 100.05)],
        targets=[(t, point) for t in times], target_stamps=times, target_received=times, tcp=[(10.4, point)],
        ik=[(9.8, '', 'stale_target_stopping')], ik_codes=[(9.8, 'stale_target_stopping')])
    held = _measure_point(probe, point, 10.0, 11.5, held=True)
    assert held['held_at_publish'] and abs(held['resumed_ms'] - 300.0) < 1e-6
    assert abs(held['max_gap_ms'] - 80.0) < 1e-6 and held['stale_stops'] == 0
    plain = _measure_point(probe, point, 10.0, 11.5)
    assert not plain['held_at_publish'] and plain['resumed_ms'] is None and plain['max_gap_ms'] > 700.0


@pytest.mark.ros
@pytest.mark.slow
def test_points_published_after_a_reset_meet_a_streaming_arm(tmp_path):
    """`rev bench referring --procedure reset` over DDS, 5 points: each one 0.6-1.8 s after a
    /sim/reset + /rev/reset (a point published during the arm side's resync once waited for the
    resync to end). Every point gets its plan, no stale stop follows it, and no gap in the stream
    comes near ik_node's 0.2 s stale timeout (bounds far above the idle figures, so that a loaded
    machine does not fail it)."""
    pytest.importorskip('rclpy')
    out = tmp_path / 'referring.json'
    code = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', 'bench', 'referring', '--procedure', 'reset',
                           '--points', '5', '--out', str(out)],
                          capture_output=True, text=True, timeout=600)
    assert code.returncode == 0, code.stdout[-3000:] + code.stderr[-3000:]
    figures = json.loads(out.read_text())
    rows = figures['points']
    assert figures['summary']['procedure'] == 'reset' and len(rows) == 5
    assert all(r['anchors_ms'] is not None and r['anchors_ms'] < 1000.0 for r in rows), rows
    # the first point also starts the stack's first episode, whose start-up a loaded machine can
    # stall (ik_node's own executor, the stream's liveliness lease): not what this test is about
    assert [r['stale_stops'] for r in rows[1:]] == [0] * 4, rows
    assert all(r['max_gap_ms'] is not None and r['max_gap_ms'] < 180.0 for r in rows[1:]), rows
