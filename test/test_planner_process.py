"""PlannerProcess: policy_node's planner in a child process plans exactly what the same
PolicyController plans on a thread, gives up a step on preempt, survives the death of its
child (the request in flight fails with the reason, a new child takes over, `epoch` counts it),
refuses a bad checkpoint in one line, keeps torch out of the node's process and plans under
SCHED_FIFO when asked (planner_priority)."""
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from rev_ros.paths import checkpoint_path
from rev_ros.rollout.observation import LiveObservation
from rev_ros.rollout.planner_process import PlannerProcess, PlanningError
from rev_ros.rollout.planner_thread import PlannerThread
from rev_ros.rollout.policy_loading import PolicySpec, build_controller

CKPT = str(checkpoint_path('pick_place'))
POINT = np.array([0.30, 0.05, 0.15])


def _obs(x=0.25):
    rgb = np.random.default_rng(3).integers(0, 255, (128, 128, 3), dtype=np.uint8)
    return LiveObservation(rgb, np.array([x, 0.0, 0.20, 1.0, 0.0, 0.0, 0.0]), 0.07)


class _Waiter:
    def __init__(self):
        self.event, self.anchors = threading.Event(), []

    def on_anchors(self, anchors, ks):
        self.anchors.append((np.array(anchors), list(ks)))

    def result(self, planner, timeout=60.0):
        """The next result (errors raised), or None once the planner is idle without one."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.event.wait(0.5)
            self.event.clear()
            result = planner.poll()
            if result is not None or not planner.busy:
                return result
        raise AssertionError('no result in time')


def _requests():
    return [('reset', [POINT]), ('step', None), ('step', None), ('splice', [POINT + 0.1]), ('step', None)]


def _run(planner, waiter):
    out = []
    for kind, points in _requests():
        planner.submit(_obs(), kind, points=points, seq=None, new=True if kind == 'splice' else None)
        result = waiter.result(planner)
        out.append((result.chunk, result.segment.anchors, result.segment.ks, planner.done))
    return out


def test_process_plans_exactly_what_the_thread_plans():
    spec = PolicySpec(CKPT)
    thread_waiter, process_waiter = _Waiter(), _Waiter()
    controller, info = build_controller(spec)
    controller.policy.on_anchors = thread_waiter.on_anchors
    in_thread = PlannerThread(controller, on_result=thread_waiter.event.set, info=info)
    in_process = PlannerProcess(spec, on_result=process_waiter.event.set, on_anchors=process_waiter.on_anchors)
    try:
        assert in_process.info.encoder_type == info.encoder_type and in_process.info.ddim_steps == info.ddim_steps
        expected, got = _run(in_thread, thread_waiter), _run(in_process, process_waiter)
    finally:
        in_thread.stop()
        in_process.stop()
    for (chunk_a, anchors_a, ks_a, done_a), (chunk_b, anchors_b, ks_b, done_b) in zip(expected, got):
        assert len(chunk_a) == len(chunk_b) > 0
        for (pose_a, open_a), (pose_b, open_b) in zip(chunk_a, chunk_b):
            np.testing.assert_array_equal(pose_a, pose_b)
            assert open_a == open_b
        np.testing.assert_array_equal(anchors_a, anchors_b)
        assert ks_a == ks_b and done_a == done_b
    assert len(process_waiter.anchors) == len(thread_waiter.anchors) == len(_requests())
    for (a, ks_a), (b, ks_b) in zip(thread_waiter.anchors, process_waiter.anchors):
        np.testing.assert_array_equal(a, b)
        assert ks_a == ks_b


def test_warm_up_loads_the_time_scaler_before_the_first_request():
    """Loaded on the first time-scaled segment, the kinematics model made that step ~150 ms slow
    (policy_node's stream ran dry once per node start)."""
    cold, _ = build_controller(PolicySpec(CKPT, warm_up=False))
    warm, _ = build_controller(PolicySpec(CKPT))
    assert cold._kin is None
    assert warm._kin is not None and warm._max_qd is not None


def test_preempt_kill_and_restart():
    waiter = _Waiter()
    planner = PlannerProcess(PolicySpec(CKPT, warm_up=False), on_result=waiter.event.set)
    try:
        planner.submit(_obs(), 'reset', points=[POINT])
        assert waiter.result(planner).chunk
        assert not planner.preempt()  # nothing in flight
        planner.configure(ddim_steps=100)  # a step of about a second: the preempt lands inside it
        planner.submit(_obs())
        assert planner.preempt()      # a step is given up: no result
        assert waiter.result(planner) is None and not planner.busy
        planner.configure(ddim_steps=10)
        pid = planner.pid
        planner.submit(_obs())
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(PlanningError, match='exited'):
            waiter.result(planner)
        planner.submit(_obs())  # while the new child starts: dropped once it is up (its state is new)
        with pytest.raises(PlanningError, match='dropped'):
            waiter.result(planner)
        end = time.monotonic() + 60.0
        while planner.epoch == 0 and time.monotonic() < end:
            time.sleep(0.1)
        assert planner.epoch == 1 and planner.pid not in (None, pid)
        planner.submit(_obs(), 'reset', points=[])
        assert waiter.result(planner).chunk  # the new child plans
    finally:
        planner.stop()
    assert planner._proc.poll() == 0  # it exited when told to


def test_bad_checkpoint_is_one_clear_error(tmp_path):
    from rev_core.checkpoint import CheckpointError
    with pytest.raises(CheckpointError, match=str(tmp_path)):
        PlannerProcess(PolicySpec(str(tmp_path)))


def test_the_node_side_never_imports_torch():
    code = ('import sys; from rev_ros.rollout.planner_process import PlannerProcess; '
            'from rev_ros.rollout.policy_loading import PolicySpec; '
            f'p = PlannerProcess(PolicySpec({CKPT!r}, warm_up=False)); p.stop(); '
            'print("torch" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'False'


@pytest.mark.skipif(not hasattr(os, 'sched_getscheduler'), reason='Linux scheduling calls')
def test_priority_puts_the_planning_thread_under_sched_fifo_once_loaded():
    """The child plans on its main thread (one torch thread): with scope 'all' it runs SCHED_FIFO at the
    spec's priority where the kernel grants it (root, as CI here), and the normal scheduler
    with priority 0."""
    granted = _fifo_granted()
    for priority, policy in ((10, os.SCHED_FIFO if granted else os.SCHED_OTHER), (0, os.SCHED_OTHER)):
        planner = PlannerProcess(PolicySpec(CKPT, warm_up=False, priority=priority, priority_scope='all'))
        try:
            assert os.sched_getscheduler(planner.pid) == policy, priority
            if policy == os.SCHED_FIFO:
                assert os.sched_getparam(planner.pid).sched_priority == priority
        finally:
            planner.stop()


def _fifo_granted() -> bool:
    out = subprocess.run([sys.executable, '-c', 'import os; os.sched_setscheduler(0, os.SCHED_FIFO, '
                          'os.sched_param(1))'], capture_output=True)
    return out.returncode == 0


@pytest.mark.skipif(not hasattr(os, 'sched_getscheduler'), reason='Linux scheduling calls')
def test_reaction_scope_plans_on_the_normal_scheduler_but_for_new_points_until_their_anchors():
    """priority_scope 'reaction': the loaded child waits on the normal scheduler; _Urgency puts
    the planning thread under SCHED_FIFO for a plan with new points and back at its anchors."""
    granted = _fifo_granted()
    planner = PlannerProcess(PolicySpec(CKPT, warm_up=False, priority=10, priority_scope='reaction'))
    try:
        assert os.sched_getscheduler(planner.pid) == os.SCHED_OTHER
    finally:
        planner.stop()
    code = ('import os\n'
            'from rev_ros.rollout.planner_process import _Urgency\n'
            'u = _Urgency(7, "reaction")\n'
            'u.begin(); during = os.sched_getscheduler(0)\n'
            'u.end(); after = os.sched_getscheduler(0)\n'
            'off = _Urgency(0, "reaction"); off.begin(); idle = os.sched_getscheduler(0)\n'
            'print(during == os.SCHED_FIFO, after == os.SCHED_OTHER, idle == os.SCHED_OTHER)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(granted), 'True', 'True'], out.stdout


def _nice_through_a_plan(scope: str) -> tuple[dict, bool]:
    """_Urgency(nice -5, `scope`) in a child in its own session (so that the test's own task
    group is not touched): {'value': its nice, 'seen': [[thread nice, group nice or None]] at
    start-up, after begin() and after end()}, and whether the nice was refused (and said)."""
    import json
    code = ('import json, os, threading\n'
            'from rev_ros.rollout.planner_process import _Urgency, _autogroup_enabled, AUTOGROUP\n'
            'tid = threading.get_native_id()\n'
            'def now():\n'
            '    group = int(open(AUTOGROUP).read().split()[-1]) if _autogroup_enabled() else None\n'
            '    return [os.getpriority(os.PRIO_PROCESS, tid), group]\n'
            f'u = _Urgency(0, "{scope}", -5)\n'
            'seen = [now()]\n'
            'u.begin(); seen.append(now())\n'
            'u.end(); seen.append(now())\n'
            'print(json.dumps({"value": u.nice.value, "seen": seen}))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60,
                         start_new_session=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout), 'asked for nice -5' in out.stderr


@pytest.mark.skipif(not hasattr(os, 'setpriority'), reason='Linux scheduling calls')
def test_planner_nice_holds_for_a_reaction_on_the_thread_and_its_session_group():
    """planner_nice -5, scope 'reaction': nice 0 while waiting, -5 on the planning thread (and on
    its session's autogroup, where the kernel has them) from begin() to end(), then 0 again; an
    unprivileged process is told once and stays at 0."""
    got, refused = _nice_through_a_plan('reaction')
    groups = [g for _, g in got['seen']]
    if refused:  # no permission: said once, never asked for again
        assert got['value'] == 0 and [n for n, _ in got['seen']] == [0, 0, 0]
    else:
        assert got['value'] == -5 and [n for n, _ in got['seen']] == [0, -5, 0], got
        assert groups in ([None] * 3, [0, -5, 0]), groups


@pytest.mark.skipif(not hasattr(os, 'setpriority'), reason='Linux scheduling calls')
def test_planner_nice_with_scope_all_holds_for_every_plan():
    """Scope 'all': the nice is set at start-up and stays through begin() and end()."""
    got, refused = _nice_through_a_plan('all')
    groups = [g for _, g in got['seen']]
    if refused:  # no permission: said once, stays at 0
        assert got['value'] == 0 and [n for n, _ in got['seen']] == [0, 0, 0]
    else:
        assert got['value'] == -5 and [n for n, _ in got['seen']] == [-5, -5, -5], got
        assert groups in ([None] * 3, [-5, -5, -5]), groups
