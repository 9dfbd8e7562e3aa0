"""TickLoop (sim_bridge_node's physics ticks and state publisher): each job on its own grid,
no burst after a slow tick, an exception reported and the loop going on, a live period change,
a stop that ends the thread."""
import time

from sim_bridge.tick_loop import TickLoop


def _wait(cond, timeout=5.0):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        time.sleep(0.005)
    return cond()


def test_two_jobs_keep_their_own_rates():
    loop = TickLoop({'fast': (lambda: 0.005, lambda: None), 'slow': (lambda: 0.02, lambda: None)})
    assert _wait(lambda: loop.ticks['slow'] >= 10)
    loop.stop()
    # 4x the rate, loosely (a loaded machine delays both): clearly more fast ticks than slow
    assert loop.ticks['fast'] >= 2 * loop.ticks['slow']
    assert not loop.alive


def test_a_slow_tick_is_not_followed_by_a_burst():
    times, slow_end = [], []

    def tick():
        times.append(time.monotonic())
        if len(times) == 5:
            time.sleep(0.1)  # ten slots of 10 ms missed
            slow_end.append(time.monotonic())

    loop = TickLoop({'job': (lambda: 0.01, tick)})
    assert _wait(lambda: len(times) >= 15)
    loop.stop()
    t = slow_end[0]
    assert sum(t <= x <= t + 0.03 for x in times) <= 4  # a burst would run the 10 missed slots


def test_an_exception_is_reported_and_the_loop_goes_on():
    errors, count = [], []

    def tick():
        count.append(1)
        if len(count) == 2:
            raise RuntimeError('boom')

    loop = TickLoop({'job': (lambda: 0.005, tick)}, on_error=lambda job, err: errors.append((job, str(err))))
    assert _wait(lambda: len(count) >= 5)
    loop.stop()
    assert errors == [('job', 'boom')]


def test_a_period_change_takes_effect_at_the_next_tick():
    period = [0.2]
    loop = TickLoop({'job': (lambda: period[0], lambda: None)})
    time.sleep(0.05)
    assert loop.ticks['job'] == 0
    period[0] = 0.005  # read again after the first tick
    assert _wait(lambda: loop.ticks['job'] >= 10, timeout=3.0)
    loop.stop()
