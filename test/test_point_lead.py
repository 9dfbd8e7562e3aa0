"""PolicyController leads a moving point: the policy is aimed at where the point will be when
the arm reaches its anchor (constant velocity), for that step only."""
import numpy as np
import pytest

from helpers.tiny_policy import tiny_parts, tiny_policy
from rev_ros.rollout.policy_controller import ControllerConfig, PolicyController

N1, N2 = 8, 5
DT = 1.0 / 30.0
V = np.array([0.1, 0.0, 0.0])  # 10 cm/s along +x


@pytest.fixture(scope='module')
def parts():
    return tiny_parts(N1, N2)


class _Obs:
    """The controller's observation protocol at the policy's last anchor."""

    def __init__(self, pol, demo, time_s):
        h = pol.history[-1]
        self.rgb, self.tcp_pose, self.gripper_m, self.time_s = demo.images[0], h[:7], 0.08 * (1 - h[7]), time_s


def _controller(parts, **cfg):
    pol, demo = tiny_policy(parts, trace=False)
    seen = []
    step = pol.step

    def spy(obs):
        seen.append([p.copy() for p in pol.points])
        return step(obs)
    pol.step = spy
    return PolicyController(pol, ControllerConfig(control_dt=DT, time_scale_referring=False, **cfg)), pol, demo, seen


def _feed(ctl, start, t0, t1):
    """Positions of a point moving at V from `start`, every 1/30 s over [t0, t1]."""
    for t in np.arange(t0, t1 + 1e-9, DT):
        ctl.set_referring_points([start + V * t], t=t)


def test_a_moving_point_is_led_by_its_velocity_times_the_time_to_its_anchor(parts):
    ctl, pol, demo, seen = _controller(parts)
    start = np.array([0.30, 0.0, 0.25])
    ctl.set_referring_points([start], t=0.0)
    ctl.next_chunk(_Obs(pol, demo, 0.0))  # TPP: the slot k
    k, i = pol.ks[0], pol.i
    assert k is not None and k > i
    _feed(ctl, start, DT, 0.3)
    np.testing.assert_allclose(ctl.point_velocity()[0], V, atol=1e-9)
    ctl.next_chunk(_Obs(pol, demo, 0.35))  # the chunk starts 50 ms after the last position seen
    ahead = 0.35 - 0.3 + (k - i) * (N2 - 1) * DT + ControllerConfig.point_lead_s
    np.testing.assert_allclose(seen[-1][0], start + V * 0.3 + V * ahead, atol=1e-9)
    np.testing.assert_allclose(pol.points[0], start + V * 0.3, atol=1e-12)  # told for that step only
    assert pol.ks[0] == k  # the same slot: a re-target, not a new point


def test_no_lead_when_off_when_still_or_without_times(parts):
    start = np.array([0.30, 0.0, 0.25])
    for cfg, times in (({'lead_moving_points': False}, True), ({}, False)):
        ctl, pol, demo, seen = _controller(parts, **cfg)
        ctl.set_referring_points([start], t=0.0)
        ctl.next_chunk(_Obs(pol, demo, 0.0))
        for t in np.arange(DT, 0.3, DT):
            ctl.set_referring_points([start + V * t], t=t if times else None)
        ctl.next_chunk(_Obs(pol, demo, 0.35))
        np.testing.assert_allclose(seen[-1][0], pol.points[0], atol=1e-12)
    ctl, pol, demo, seen = _controller(parts)  # a still point: zero velocity, no shift
    ctl.set_referring_points([start], t=0.0)
    ctl.next_chunk(_Obs(pol, demo, 0.0))
    assert pol.ks[0] is not None and pol.ks[0] > pol.i
    for t in np.arange(DT, 0.3, DT):
        ctl.set_referring_points([start], t=t)
    ctl.next_chunk(_Obs(pol, demo, 0.35))
    np.testing.assert_allclose(ctl.point_velocity()[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(seen[-1][0], start, atol=1e-12)


def test_the_lead_is_capped_and_a_new_point_restarts_the_estimate(parts):
    ctl, pol, demo, seen = _controller(parts, max_point_lead_m=0.02)
    start = np.array([0.30, 0.0, 0.25])
    ctl.set_referring_points([start], t=0.0)
    ctl.next_chunk(_Obs(pol, demo, 0.0))
    _feed(ctl, start, DT, 0.3)
    ctl.next_chunk(_Obs(pol, demo, 0.35))
    assert np.linalg.norm(seen[-1][0] - pol.points[0]) == pytest.approx(0.02)
    far = start + np.array([0.0, 0.2, 0.0])  # 20 cm away: a new point
    assert ctl.set_referring_points([far], t=0.4) == 'new'
    assert ctl.point_velocity() is None
