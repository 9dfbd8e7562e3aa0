"""StreamPlayer and TargetStream together: the node's queue (TargetStream) sends each change to
the player, which streams one target per tick and may run ahead of the node; late splices skip
the instants already streamed (but keep MIN_BLEND targets to blend), so the stream stays
continuous."""
import numpy as np
import pytest

from rev_ros.rollout.stream_player import StreamPlayer
from rev_ros.rollout.target_stream import MIN_BLEND, TargetStream


def _line(start, end, n):
    """n targets from start to end (3,) m, identity orientation."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    return [(np.concatenate([start + (end - start) * (m + 1) / n, [0, 0, 0, 1]]), 0.05) for m in range(n)]


def _pair(open_=True):
    player = StreamPlayer()
    stream = TargetStream(sink=player.apply)
    player.apply(('open', open_))
    return stream, player


def _play(player, ticks):
    return [out for out in (player.next(0.0) for _ in range(ticks)) if out is not None]


def test_the_player_streams_what_the_stream_queued_and_the_stream_learns_it():
    stream, player = _pair()
    chunk = _line([0.2, 0.0, 0.2], [0.3, 0.0, 0.2], 8)
    stream.push(chunk)
    out = _play(player, 3)
    assert [tuple(p[:3]) for p, _ in out] == [tuple(p[:3]) for p, _ in chunk[:3]]
    done = stream.sync(player.last_seq)
    assert done == [0, 1, 2] and len(stream) == 5 and stream.last.seq == 2


def test_closed_streams_nothing_and_a_hold_pose_fills_an_empty_queue_until_a_plan_comes():
    stream, player = _pair(open_=False)
    stream.push(_line([0.2, 0.0, 0.2], [0.3, 0.0, 0.2], 4))
    assert _play(player, 3) == [] and player.last_seq == -1
    stream.clear()
    player.apply(('open', True))
    hold = np.array([0.25, 0.0, 0.2, 0, 0, 0, 1.0])
    player.apply(('hold', hold, 0.07))
    out = _play(player, 2)
    assert len(out) == 2 and np.array_equal(out[0][0], hold) and out[0][1] == 0.07
    stream.push(_line([0.25, 0.0, 0.2], [0.3, 0.0, 0.2], 2))  # the first plan clears the hold
    assert len(_play(player, 4)) == 2


def test_an_empty_queue_while_a_plan_is_coming_counts_dry_ticks():
    _stream, player = _pair()
    _play(player, 2)
    assert player.dry_ticks == 0
    player.apply(('expecting', True))
    _play(player, 3)
    assert player.dry_ticks == 3


@pytest.mark.parametrize('ahead', [0, 1, 3])
def test_a_splice_the_player_has_run_past_skips_the_instants_already_streamed(ahead):
    """The node chose splice target seq 2; the player streamed `ahead` targets past it before
    the new plan arrived, and the node's view (sync) may lag behind the player's."""
    stream, player = _pair()
    old = _line([0.2, 0.0, 0.2], [0.4, 0.0, 0.2], 10)  # 2 cm per target along x
    stream.push(old)
    streamed = _play(player, 3 + ahead)        # targets 0, 1, 2 and `ahead` more
    stream.sync(2)                            # the node knows up to the splice target only
    new = _line(old[2][0][:3], [0.3, 0.1, 0.2], 8)
    stream.splice(2, new)
    streamed += _play(player, 12)
    xyz = np.array([p[:3] for p, _ in streamed])
    steps = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    # blended from the stream as it is: no step back to an instant already streamed (that would
    # be 4-8 cm here), at most a little more than the old 2 cm steps while the plans diverge
    assert np.max(steps) < 0.035, steps
    assert np.allclose(xyz[-1], new[-1][0][:3])   # and the new plan's anchor is reached exactly
    skipped = min(ahead, 8 - MIN_BLEND)          # at least MIN_BLEND targets are left to blend
    assert len(streamed) == 3 + ahead + 8 - skipped  # none repeated or lost


@pytest.mark.parametrize('ahead', [5, 7])
def test_a_very_late_splice_keeps_enough_targets_to_blend_without_a_jump(ahead):
    """The new plan (9 targets to an anchor 8 cm to the side) arrives `ahead` ticks after its
    splice target was streamed. Skipping all of them left 2-4 targets to blend into the anchor:
    steps of 2.9 and 4.5 cm against the 1 cm of the stream (CI saw a 3.1 cm one over DDS). With
    MIN_BLEND targets kept the plan runs a few ticks behind its time and no step exceeds 2 cm."""
    stream, player = _pair()
    old = _line([0.2, 0.0, 0.2], [0.32, 0.0, 0.2], 12)  # 1 cm per target along x
    stream.push(old)
    streamed = _play(player, 3 + ahead)
    stream.sync(2)
    new = _line(old[2][0][:3], [0.30, 0.08, 0.2], 9)
    stream.splice(2, new)
    streamed += _play(player, 14)
    xyz = np.array([p[:3] for p, _ in streamed])
    assert np.max(np.linalg.norm(np.diff(xyz, axis=0), axis=1)) < 0.021
    assert np.allclose(xyz[-1], new[-1][0][:3])
    assert len(streamed) == 3 + ahead + MIN_BLEND


def test_unfollow_and_the_track_reach_the_player():
    stream, player = _pair()
    anchor = np.array([0.3, 0.0, 0.2])
    chunk = _line([0.2, 0.0, 0.2], anchor, 2)
    stream.push(chunk, follow=[(), ((0, 1.0, anchor),)])
    player.apply(('follow', True, 0.0, 0.08))
    player.apply(('track', 0.0, anchor[None]))
    player.apply(('track', 0.1, (anchor + [0.0, 0.005, 0.0])[None]))  # moving at 5 cm/s in y
    first, followed = player.next(0.1), player.next(0.1)
    assert np.allclose(first[0], chunk[0][0])
    assert np.allclose(followed[0][:3], anchor + [0.0, 0.005, 0.0])  # the anchor target follows the point
    stream.push(chunk, follow=[(), ((0, 1.0, anchor),)])
    stream.stop_following()
    _, still = player.next(0.1), player.next(0.1)
    assert np.allclose(still[0], chunk[1][0])


def test_an_unknown_command_is_refused():
    with pytest.raises(ValueError):
        StreamPlayer().apply(('jump', 1))
