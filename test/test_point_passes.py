"""PointPasses: a point is passed when its anchor target is streamed, and only a plan of its own
list counts (the `rev bench referring` miss: an old point's queued anchor passed a new point)."""
from types import SimpleNamespace

import numpy as np

from rev_ros.rollout.point_passes import PointPasses
from rev_ros.rollout.target_stream import TargetStream


def _chunk(start, end, n=6):
    """n targets from start to end (3,), identity orientation, the last one at `end`."""
    return [(np.concatenate([start + (end - start) * (m + 1) / n, [0, 0, 0, 1]]), 0.05) for m in range(n)]


def _queued(stream, passes, chunk, ks, i=0, generation=None):
    stream.push(chunk)
    segment = SimpleNamespace(i=i, ks=ks)
    passes.watch(segment, chunk, stream.queue, passes.generation if generation is None else generation)


def _next(stream):
    """Stream the next queued target as the node learns it from the player (sync): its seq."""
    if not stream.queue:
        return None
    seq = stream.queue[0].seq
    stream.sync(seq)
    return seq


def _stream_all(stream, passes):
    while (seq := _next(stream)) is not None:
        passes.streamed(seq)


def test_a_point_is_passed_when_its_anchor_target_goes_out_not_before():
    stream, passes = TargetStream(), PointPasses()
    passes.new_list(1)
    _queued(stream, passes, _chunk(np.zeros(3), np.array([0.3, 0.0, 0.2])), ks=[1])
    for _ in range(5):
        passes.streamed(_next(stream))
    assert passes.passed == [False]
    passes.streamed(_next(stream))  # the anchor, the chunk's last target
    assert passes.passed == [True] and passes.all_passed


def test_a_point_further_ahead_is_not_passed_by_this_segment():
    stream, passes = TargetStream(), PointPasses()
    passes.new_list(2)
    _queued(stream, passes, _chunk(np.zeros(3), np.array([0.3, 0.0, 0.2])), ks=[1, 4])
    _stream_all(stream, passes)
    assert passes.passed == [True, False] and not passes.all_passed


def test_an_old_points_queued_anchor_does_not_pass_the_new_point():
    stream, passes = TargetStream(), PointPasses()
    passes.new_list(1)
    _queued(stream, passes, _chunk(np.zeros(3), np.array([0.27, 0.04, 0.22])), ks=[1])
    asked = passes.generation
    passes.new_list(1)  # a new point replaces the old one while the old anchor is still queued
    _stream_all(stream, passes)
    assert passes.passed == [False], 'the old anchor passed the new point'
    # a plan asked for before the new list arrived (a reset or splice in flight) counts neither
    _queued(stream, passes, _chunk(np.array([0.27, 0.04, 0.22]), np.array([0.2, 0.0, 0.1])), ks=[1],
            generation=asked)
    _stream_all(stream, passes)
    assert passes.passed == [False]


def test_a_splice_forgets_the_anchors_it_replaced_and_a_gone_anchor_passes_at_once():
    stream, passes = TargetStream(), PointPasses()
    passes.new_list(1)
    chunk = _chunk(np.zeros(3), np.array([0.3, 0.0, 0.2]))
    _queued(stream, passes, chunk, ks=[1])
    first = stream.queue[0].seq
    passes.forget_after(first)  # the targets after the first were replaced by a new plan
    _stream_all(stream, passes)
    assert passes.passed == [False]
    passes.watch(SimpleNamespace(i=0, ks=[1]), chunk, stream.queue, passes.generation)  # no longer queued
    assert passes.passed == [True]


def test_clearing_the_list_leaves_nothing_to_pass():
    stream, passes = TargetStream(), PointPasses()
    passes.new_list(1)
    _queued(stream, passes, _chunk(np.zeros(3), np.array([0.3, 0.0, 0.2])), ks=[1])
    passes.new_list(0)
    _stream_all(stream, passes)
    assert passes.passed == [] and passes.all_passed
