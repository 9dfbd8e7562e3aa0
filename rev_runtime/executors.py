"""The executor every process of the project spins, and a cross-thread wake-up that works with it.

By default rclpy's SingleThreadedExecutor. `REV_EXECUTOR=events` picks rclpy's EventsExecutor
(`rclpy.experimental`, in Jazzy's rclpy since 7.1.4; the SingleThreadedExecutor where it is
missing): its event queue is C++, so a message costs far less Python than the wait set the
SingleThreadedExecutor rebuilds on every spin (`rev bench executor`, docs/BENCHMARKS.md). It is
not the default because it serves a flood of messages before the timers: policy_node fuzzed in
the full stack (test_fault_fuzz.py) streamed far fewer targets with it.

The EventsExecutor does not dispatch guard conditions ("Guard conditions not supported"), so a
worker thread that must wake the executor uses ThreadWake: a guard condition under the
SingleThreadedExecutor, a cancelled one-shot timer that the worker resets under the
EventsExecutor (the callback runs about 1 ms later on the executor's thread).
"""
import os

EXECUTOR_ENV = 'REV_EXECUTOR'
EXECUTOR_KINDS = ('events', 'single')
WAKE_PERIOD_S = 0.001


def executor_kind() -> str:
    """'single' or 'events', from REV_EXECUTOR (default 'single'; 'events' falls back to
    'single' when the EventsExecutor cannot be imported). An unknown value raises ValueError."""
    kind = os.environ.get(EXECUTOR_ENV, '').strip().lower() or 'single'
    if kind not in EXECUTOR_KINDS:
        raise ValueError(f'{EXECUTOR_ENV} must be one of {EXECUTOR_KINDS}, got {kind!r}')
    if kind == 'events':
        import importlib.util
        if importlib.util.find_spec('rclpy.experimental') is None:
            return 'single'
    return kind


def make_executor(context=None, kind=None):
    """A new executor of `kind` ('events' / 'single'; None: `executor_kind()`) on `context`
    (None: the default context)."""
    if (kind or executor_kind()) == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)


class ThreadWake:
    """Runs `callback()` on the executor's thread soon after `trigger()` is called from any
    thread (several triggers before it runs may give one call)."""

    def __init__(self, node, callback):
        self._callback = callback
        if executor_kind() == 'events':
            self._timer = node.create_timer(WAKE_PERIOD_S, self._fire)
            self._timer.cancel()
            self.trigger = self._timer.reset
        else:
            self._timer = None
            self.trigger = node.create_guard_condition(callback).trigger

    def _fire(self) -> None:
        self._timer.cancel()
        self._callback()
