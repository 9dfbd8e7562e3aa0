"""Failure classification of evaluated episodes on hand-made traces."""
import numpy as np

from rev_ros.evaluation.outcomes import EpisodeTrace, classify_failure, grasp_offset

START = np.array([0.25, 0.0, 0.02])


def _trace(kind='pick_place', object_z=(0.02, 0.02), end=None, opening_end=0.08, closes_at=3, **kw):
    tcp = np.tile(START + [0.0, 0.0, 0.05], (10, 1))
    tcp[closes_at] = START + [0.03, 0.0, 0.0]
    opening = np.full(9, 0.08)
    if closes_at is not None:
        opening[closes_at:] = 0.0
    opening[-1] = opening_end
    path = np.array([[START[0], START[1], z] for z in object_z])
    end = path[-1] if end is None else np.asarray(end)
    args = dict(kind=kind, tcp=tcp, target_opening=opening, object_start=START, object_path=path,
                object_end=end, finished=True, task_success=False, point_ok=True)
    args.update(kw)
    return EpisodeTrace(**args)


def test_each_failure_is_named():
    assert classify_failure(_trace(task_success=True)) is None
    assert classify_failure(_trace(task_success=True, point_ok=False)) == 'point_missed'
    assert classify_failure(_trace(finished=False)) == 'time_out'
    missed = _trace()
    assert classify_failure(missed) == 'grasp_missed'
    assert abs(grasp_offset(missed) - 0.03) < 1e-9  # tcp 3 cm off the cube when the gripper closed
    assert grasp_offset(_trace(closes_at=None)) is None
    descending = _trace()
    descending.tcp[3] = START + [0.0, 0.0, 0.06]   # closed while still 6 cm above the cube ...
    descending.tcp[5] = START + [0.01, 0.0, 0.015]  # ... the fingers met it two steps later
    assert abs(grasp_offset(descending) - np.hypot(0.01, 0.015)) < 1e-9
    assert abs(grasp_offset(descending, window_s=1.0 / 30) - 0.05) < 1e-9  # window ends before step 5
    assert classify_failure(_trace(object_z=(0.02, 0.12), end=START, opening_end=0.0)) == 'dropped'
    assert classify_failure(_trace(object_z=(0.02, 0.12), end=START + [0.2, 0, 0])) == 'placed_outside_target'
    assert classify_failure(_trace(kind='lift', object_z=(0.02, 0.12), end=START)) == 'dropped'
    assert classify_failure(_trace(kind='push')) == 'grasp_missed'
    assert classify_failure(_trace(kind='push', end=START + [0.1, 0, 0])) == 'placed_outside_target'
