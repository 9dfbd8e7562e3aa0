"""The `moving` setting: the point moves during the episode, the controller follows it, and RePR
is taken against the point's position at the time of closest approach."""
import numpy as np

from rev_ros.evaluation.moving_points import MovingPoints, moving_distance


def _line(t):
    return np.array([[0.3 + 0.1 * t, 0.0, 0.2]])  # 10 cm/s along +x


def test_closest_approach_is_taken_against_the_point_at_that_time():
    times = np.arange(0.0, 2.0, 1 / 30)
    tcp = np.array([_line(t)[0] + [0.0, 0.03 + abs(t - 1.0), 0.0] for t in times])  # 3 cm off at t = 1 s
    assert abs(moving_distance(tcp, times, _line) - 0.03) < 1e-9
    static = np.tile(_line(1.0)[0], (len(times), 1))  # the tcp parked where the point is at t = 1 s
    assert moving_distance(static, times, _line) < 1e-9
    shifted = static.copy()
    shifted[:, 1] += 0.01
    assert abs(moving_distance(shifted, times + 5.0, _line) - 0.01) < 1e-9  # times start at the first sample


class _Obs:
    def __init__(self, t):
        self.time_s = t


class _Recorder:
    """The controller protocol, recording what it was told."""

    def __init__(self):
        self.calls, self.done = [], False

    def reset(self, obs):
        self.calls.append(('reset', obs.time_s))

    def set_referring_points(self, points, t=None):
        self.calls.append(('points', np.asarray(points).copy(), t))
        return 'retargeted'

    def next_chunk(self, obs):
        self.calls.append(('chunk', obs.time_s))
        return []


def test_the_controller_is_told_where_the_point_is_before_each_chunk():
    """As a tracker at the control rate: every 1/30 s since the last chunk, up to now."""
    inner = _Recorder()
    ctl = MovingPoints(inner, _line)
    ctl.reset(_Obs(4.0))
    ctl.next_chunk(_Obs(4.0))
    ctl.next_chunk(_Obs(4.5))
    kinds = [c[0] for c in inner.calls]
    assert kinds == ['reset', 'points', 'chunk'] + ['points'] * 15 + ['chunk']
    points = np.array([c[1][0] for c in inner.calls if c[0] == 'points'])
    assert np.allclose(points[0], _line(0.0)) and np.allclose(points[-1], _line(0.5))
    assert np.max(np.linalg.norm(np.diff(points, axis=0), axis=1)) <= 0.1 / 30 + 1e-9  # 10 cm/s, 30 Hz
    times = [c[2] for c in inner.calls if c[0] == 'points']
    assert np.isclose(times[0], 4.0) and np.isclose(times[-1], 4.5)  # simulated s, the clock of obs.time_s
    assert ctl.done is False  # other attributes come from the wrapped controller
