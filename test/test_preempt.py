"""Giving up a planning step for a new point: RevPolicy.abort leaves the policy as it was, and
PlannerThread.preempt stops a running 'step' (never a splice or a reset)."""
import threading
import time

import numpy as np
import pytest

from helpers.tiny_policy import observation, tiny_parts, tiny_policy
from rev_core.policy import PlanAborted
from rev_ros.rollout.planner_thread import PlannerThread

N1, N2 = 8, 5


@pytest.fixture(scope='module')
def parts():
    return tiny_parts(N1, N2)


def test_an_aborted_step_leaves_the_policy_as_before_and_the_next_step_is_unchanged(parts):
    ref, demo = tiny_policy(parts, seed=5)
    ref.set_referring_points([[0.3, 0.0, 0.3]])
    expected = ref.step(observation(ref, demo))

    pol, _ = tiny_policy(parts, seed=5)
    pol.set_referring_points([[0.3, 0.0, 0.3]])
    before = (pol.history.copy(), list(pol.ks), pol.tpp_calls)
    calls = []
    pol.abort = lambda: len(calls) > 3 or bool(calls.append(1))  # give up at the 5th network call
    with pytest.raises(PlanAborted):
        pol.step(observation(pol, demo))
    assert np.array_equal(pol.history, before[0]) and pol.ks == before[1] and pol.tpp_calls == before[2]
    pol.abort = None
    pol.generator.manual_seed(5)  # the given-up step drew noise
    got = pol.step(observation(pol, demo))
    assert got.ks == expected.ks
    np.testing.assert_array_equal(got.anchors, expected.anchors)


def test_on_anchors_sees_the_plan_before_the_local_head_runs(parts):
    pol, demo = tiny_policy(parts)
    pol.set_referring_points([[0.3, 0.0, 0.3]])
    seen = []
    pol.on_anchors = lambda anchors, ks: seen.append((anchors.copy(), ks))
    seg = pol.step(observation(pol, demo))
    assert len(seen) == 1
    np.testing.assert_array_equal(seen[0][0], seg.anchors)
    assert seen[0][1] == seg.ks


class _SlowPolicy:
    """Steps until `abort` says stop (then PlanAborted) or `seconds` pass."""

    def __init__(self, seconds):
        self.abort, self.done, self.started, self.seconds = None, False, threading.Event(), seconds

    def step(self, _obs):
        self.started.set()
        end = time.monotonic() + self.seconds
        while time.monotonic() < end:
            if self.abort is not None and self.abort():
                raise PlanAborted('given up')
            time.sleep(0.002)
        return 'finished'


class _Controller:
    def __init__(self, seconds=1.0):
        self.policy, self.last_segment, self.points = _SlowPolicy(seconds), None, []

    def next_chunk(self, obs):
        self.last_segment = self.policy.step(obs)
        return [('pose', 0.08)]

    def set_referring_points(self, points, new=None, t=None):
        self.points = points
        return 'new'


def _wait_result(planner, timeout=3.0):
    end = time.monotonic() + timeout
    while planner.busy and time.monotonic() < end:
        result = planner.poll()
        if result is not None:
            return result
        time.sleep(0.005)
    return None


def test_preempt_gives_up_a_running_step_at_once():
    planner = PlannerThread(_Controller())
    try:
        planner.submit(None, 'step')
        assert planner.controller.policy.started.wait(2.0)
        t0 = time.monotonic()
        assert planner.preempt()
        assert _wait_result(planner) is None and not planner.busy  # no result for a given-up step
        assert time.monotonic() - t0 < 0.5
        planner.controller.policy.started.clear()
        planner.submit(None, 'splice', points=[np.zeros(3)], seq=3)  # the re-plan runs normally
        assert planner.controller.policy.started.wait(2.0)
        assert not planner.preempt()  # a splice is never given up
        result = _wait_result(planner)
        assert result is not None and result.chunk == [('pose', 0.08)] and result.segment == 'finished'
    finally:
        planner.stop()


def test_preempt_while_idle_does_nothing():
    planner = PlannerThread(_Controller(seconds=0.2))
    try:
        assert not planner.preempt()
        planner.submit(None, 'step')
        result = _wait_result(planner)
        assert result is not None and result.segment == 'finished'
    finally:
        planner.stop()
