"""A referring anchor waits for the arm: ReachHold's rule, which target of a chunk waits, the
player streaming it again until the tcp is within tolerance (or the cap), and a splice taking the
flag along (or dropping it with the skipped targets)."""
from types import SimpleNamespace

import numpy as np

from rev_ros.rollout.reach_hold import ReachHold, reach_index
from rev_ros.rollout.stream_player import TCP_FRESH_S, StreamPlayer
from rev_ros.rollout.target_stream import TargetStream


def _line(start, end, n):
    start, end = np.asarray(start, float), np.asarray(end, float)
    return [(np.concatenate([start + (end - start) * (m + 1) / n, [0, 0, 0, 1]]), 0.05) for m in range(n)]


def test_the_rule_waits_while_the_tcp_is_far_and_the_cap_is_not_reached():
    hold = ReachHold(tolerance_m=0.005, max_hold_s=0.6)
    target = np.array([0.3, 0.0, 0.2])
    assert hold.keeps(target, target + [0.02, 0, 0], 0.1)
    assert not hold.keeps(target, target + [0.004, 0, 0], 0.1)      # within tolerance
    assert not hold.keeps(target, target + [0.02, 0, 0], 0.6)       # the cap
    assert not hold.keeps(target, None, 0.0)                        # no tcp known
    assert not hold.keeps(target, [np.nan, 0, 0], 0.0)              # a NaN tcp never holds
    assert not ReachHold(max_hold_s=0.0).keeps(target, target + 1.0, 0.0)


def test_only_a_chunk_that_ends_at_a_referring_anchor_has_a_target_that_waits():
    assert reach_index(SimpleNamespace(i=2, ks=[3]), 12) == 11
    assert reach_index(SimpleNamespace(i=2, ks=[None, 3]), 12) == 11
    assert reach_index(SimpleNamespace(i=3, ks=[3]), 12) is None   # starts at the anchor
    assert reach_index(SimpleNamespace(i=2, ks=[5]), 12) is None
    assert reach_index(SimpleNamespace(i=2, ks=[]), 12) is None
    assert reach_index(SimpleNamespace(i=2, ks=[3]), 0) is None


def _pair():
    player = StreamPlayer()
    stream = TargetStream(sink=player.apply)
    player.apply(('open', True))
    player.apply(('reach', 0.005, 0.5))
    return stream, player


def test_the_player_streams_the_anchor_again_until_the_arm_is_there_then_goes_on():
    stream, player = _pair()
    chunk = _line([0.2, 0.0, 0.2], [0.3, 0.0, 0.2], 4)
    stream.push(chunk, reach=3)
    stream.push(_line([0.3, 0.0, 0.2], [0.3, 0.1, 0.2], 2))
    anchor = chunk[-1][0]
    out = []
    for n in range(10):
        now = n / 30.0
        tcp = anchor[:3] + ([0.03, 0, 0] if n < 7 else [0.001, 0, 0])  # the arm arrives at tick 7
        player.apply(('tcp', tcp, now))
        out.append(player.next(now))
    assert out[9] is None                                         # the queue ran out at tick 9
    poses = [p for p, _ in out[:9]]
    assert all(np.array_equal(p, anchor) for p in poses[3:7])     # streamed at 3, again at 4..6
    assert np.allclose(poses[7][:3], [0.3, 0.05, 0.2]) and player.held_ticks == 3
    assert player.last_seq == 5 and stream.sync(player.last_seq) == [0, 1, 2, 3, 4, 5]


def test_the_wait_ends_at_its_cap_and_without_a_fresh_tcp():
    stream, player = _pair()
    stream.push(_line([0.2, 0.0, 0.2], [0.3, 0.0, 0.2], 2), reach=1)
    stream.push(_line([0.3, 0.0, 0.2], [0.3, 0.1, 0.2], 30))
    far = np.array([0.0, 0.0, 0.0])
    ticks = 0
    for n in range(40):
        player.apply(('tcp', far, n / 30.0))
        player.next(n / 30.0)
        ticks += 1
        if player.last_seq > 1:
            break
    assert player.held_ticks == 14 and ticks == 2 + 14 + 1          # the anchor out for 0.5 s, then on
    stream2, player2 = _pair()
    stream2.push(_line([0.2, 0.0, 0.2], [0.3, 0.0, 0.2], 2), reach=1)
    stream2.push(_line([0.3, 0.0, 0.2], [0.3, 0.1, 0.2], 2))
    player2.apply(('tcp', far, 0.0))
    for n in range(3):
        player2.next(TCP_FRESH_S + 0.01 + n / 30.0)                  # the tcp is too old to wait for
    assert player2.held_ticks == 0 and player2.last_seq == 2


def test_a_splice_ends_a_wait_and_carries_the_flag_of_its_own_anchor():
    stream, player = _pair()
    stream.push(_line([0.2, 0.0, 0.2], [0.3, 0.0, 0.2], 2), reach=1)
    player.apply(('tcp', [0.0, 0.0, 0.0], 0.0))
    player.next(0.0), player.next(0.0), player.next(0.0)
    assert player.held is not None
    stream.sync(player.last_seq)
    chunk = _line([0.3, 0.0, 0.2], [0.3, 0.0, 0.3], 8)
    stream.splice(1, chunk, reach=7)
    assert player.held is None and [t.reach for t in stream.queue] == [False] * 7 + [True]
    assert [t.reach for t in player.queue][-1] is True
    # a late splice that skips targets keeps the anchor's flag on the anchor
    stream.sync(player.last_seq)
    late = TargetStream()
    late.push(_line([0.2, 0.0, 0.2], [0.3, 0.0, 0.2], 2))
    late.sync(1)
    assert late.splice(0, chunk, reach=7) == 1 and [t.reach for t in late.queue][-1] is True
