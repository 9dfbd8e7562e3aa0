"""StatusBoard: warnings per kind, held for hold_s, each kind throttled on its own."""
from rev_ros.nodes.status_board import StatusBoard


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_warning_is_held_then_expires():
    clock = FakeClock()
    board = StatusBoard(hold_s=5.0, clock=clock)
    board.state = 'running'
    assert board.level() == 'ok' and board.message() == 'running'
    board.warn('invalid_point', 'rejected: frame map unknown')
    clock.t += 4.9
    assert board.level() == 'warn' and 'map' in board.message()
    clock.t += 0.2
    assert board.level() == 'ok' and board.message() == 'running'


def test_each_kind_has_its_own_throttle():
    clock = FakeClock()
    board = StatusBoard(throttle_s=1.0, clock=clock)
    assert board.warn('budget', 'slow step') is True
    clock.t += 0.2
    assert board.warn('invalid_point', 'NaN point') is True     # another kind is not swallowed
    assert board.warn('budget', 'slow again') is False
    clock.t += 1.0
    assert board.warn('budget', 'slow once more') is True


def test_newest_warning_is_the_message_and_clear_removes_one_kind():
    clock = FakeClock()
    board = StatusBoard(clock=clock)
    board.warn('stale', 'no camera')
    clock.t += 0.1
    board.warn('invalid_point', 'NaN point')
    assert board.message() == 'NaN point'
    assert list(board.active()) == ['stale', 'invalid_point']
    board.clear('invalid_point')
    assert board.message() == 'no camera'
