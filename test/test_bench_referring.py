"""rev bench referring counts stale stops, not status reports."""
from rev_ros.bench.referring import stale_stop_times


def test_a_stale_stop_is_counted_once_however_long_it_holds():
    codes = [(0.0, 'ok'), (0.1, 'stale_target_stopping'), (0.2, 'stale_target_stopping'), (0.3, 'holding'),
             (0.4, 'holding'), (0.5, 'ok'), (0.6, 'stale_target_stopping'), (0.7, 'ok')]
    assert stale_stop_times(codes) == [0.1, 0.6]
    assert stale_stop_times([(0.0, 'holding'), (0.1, 'ok')]) == []
