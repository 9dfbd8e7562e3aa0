"""Metrics against hand-computed values."""
import math

import numpy as np
import pytest

from rev_core import metrics as M


def test_repr_sur_sms_by_hand():
    line = np.stack([np.linspace(0, 1, 11), np.zeros(11), np.zeros(11)], 1)  # steps of 0.1 m
    trajs = [line, line + [0, 0.04, 0], line + [0, 0.2, 0]]
    point = np.array([0.5, 0.0, 0.0])
    points = [point] * 3
    assert M.closest_distance(trajs[1], point) == pytest.approx(0.04)
    assert M.repr_rate(trajs, points) == pytest.approx(2 / 3)
    assert M.success_rate(trajs, points, [1, 0, 1]) == pytest.approx(1 / 3)
    assert M.mean_step_length(line) == pytest.approx(0.1)
    # only trajectory 0 meets the SuR criterion: s = exp(-0.1 / 0.01)
    assert M.smoothness_score(trajs, points, [1, 0, 1]) == pytest.approx(math.exp(-10))
    assert M.smoothness_score(trajs, points, [1, 1, 1], lam=0.1) == pytest.approx(math.exp(-1))
    assert math.isnan(M.smoothness_score(trajs, points, [0, 0, 0]))


def test_rms_jerk_of_cubic():
    dt = 0.01
    t = np.arange(50) * dt
    p = np.stack([t ** 3, np.zeros_like(t), np.zeros_like(t)], 1)
    assert M.rms_jerk(p, dt) == pytest.approx(6.0, rel=1e-6)  # d3/dt3 t^3 = 6
    assert M.rms_jerk(np.stack([t, t, t], 1), dt) == pytest.approx(0.0, abs=1e-6)
