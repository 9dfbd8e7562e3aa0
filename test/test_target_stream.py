"""TargetStream.splice: a new plan joins the stream after a queued target, continuous in position
and velocity, with its end anchor exact; a late plan skips the instants already streamed."""
import numpy as np

from rev_ros.rollout.target_stream import TargetStream

QUAT = [0.0, 1.0, 0.0, 0.0]


def _line(start, velocity, n):
    return [(np.concatenate([np.asarray(start) + np.asarray(velocity) * (m + 1), QUAT]), 0.08) for m in range(n)]


def _positions(stream):
    return np.array([t.pose[:3] for t in stream.queue])


def test_splice_is_continuous_and_keeps_the_anchor():
    stream = TargetStream()
    stream.push(_line([0.3, 0.0, 0.2], [0.0, 0.005, 0.0], 10))  # moving +y at 15 cm/s
    stream.sync(1)  # targets 0 and 1 were streamed
    splice = stream.splice_point(3)
    assert splice.seq == 5
    new = _line(splice.pose[:3], [0.005, 0.0, 0.0], 8)  # the new plan turns to +x
    stream.splice(splice.seq, new)
    path = np.vstack([stream.last.pose[:3][None], _positions(stream)])
    steps = np.diff(path, axis=0)
    assert len(stream) == 3 + 1 + 8
    np.testing.assert_array_equal(path[-1], new[-1][0][:3])   # the anchor is exact
    np.testing.assert_allclose(steps[:4], [[0, 0.005, 0]] * 4)  # up to the splice: the old stream
    accel = np.linalg.norm(np.diff(steps, axis=0), axis=1)
    change = np.linalg.norm(np.subtract([0.005, 0, 0], [0, 0.005, 0]))  # per step, all at once without a blend
    assert accel[3] < 0.1 * change          # velocity continuous at the splice
    assert np.max(accel) < 0.6 * change     # and the turn spread over the blend


def test_late_plan_skips_the_streamed_instants():
    stream = TargetStream()
    stream.push(_line([0.3, 0.0, 0.2], [0.0, 0.005, 0.0], 6))
    splice = stream.splice_point(1)
    stream.sync(3)              # the splice target (seq 1) and two more went out meanwhile
    new = _line(splice.pose[:3], [0.005, 0.0, 0.0], 8)
    assert stream.splice(splice.seq, new) == 2
    assert len(stream) == 6
    np.testing.assert_array_equal(_positions(stream)[-1], new[-1][0][:3])
    first = _positions(stream)[0]
    assert np.linalg.norm(first - stream.last.pose[:3]) < 0.01


def test_anchor_hold_after_time_scaling_is_exact():
    stream = TargetStream()
    stream.push(_line([0.3, 0.0, 0.2], [0.0, 0.005, 0.0], 6))
    splice = stream.splice_point(0)
    new = _line(splice.pose[:3], [0.005, 0.0, 0.0], 6)
    new += [new[-1]] * 3   # a dwell at the anchor
    stream.splice(splice.seq, new)
    tail = _positions(stream)[-4:]
    assert np.all(tail == new[-1][0][:3])
