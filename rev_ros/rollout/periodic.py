"""PeriodicThread: calls a function at a fixed rate on its own thread.

policy_node streams its targets with one: the executor's 30 Hz timer fell up to 470 ms behind
on this 2-core machine (a 200 Hz JointState subscription alone costs the SingleThreadedExecutor
about 1.2 ms of CPU per message, `rev bench executor`), and every late tick was a gap in
`rev/target_pose`. A sleeping thread wakes on time instead: it waits at most for the
interpreter lock (released by the executor every 5 ms) and for a core.

Ticks are on a fixed grid (t0 + n * period); a tick that comes late is run at once and the
ones missed meanwhile are skipped, never run in a burst.

With `priority` > 0 the thread asks Linux for real-time scheduling (SCHED_FIFO at that
priority, as ros2_control's controller manager does for its update loop): on a loaded machine
it then gets a core as soon as it wakes instead of after the processes already running there.
Without the permission (neither root nor an `rtprio` limit) it runs as before and says why in
`scheduling`.
"""
import os
import threading
import time


def check_priority(priority) -> int:
    """`priority` as an int 0-99 (0 = the normal scheduler), else ValueError."""
    if not 0 <= int(priority) <= 99:
        raise ValueError(f'priority must be 0 (normal) or a SCHED_FIFO priority 1-99, got {priority}')
    return int(priority)


def set_fifo_scheduling(priority: int) -> str:
    """Put the calling thread under SCHED_FIFO at `priority` (1-99) when permitted; 0 does nothing.

    Returns:
        The thread's scheduling in words: 'normal', 'SCHED_FIFO <priority>', or 'normal (...)'
        with the reason the kernel refused (no root, no `rtprio` limit) or the platform lacks it.
    """
    if not priority:
        return 'normal'
    if not hasattr(os, 'sched_setscheduler'):
        return 'normal (no SCHED_FIFO on this platform)'
    try:  # pid 0 is the calling thread on Linux
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except OSError as err:
        return f'normal (SCHED_FIFO {priority} refused: {err.strerror})'
    return f'SCHED_FIFO {priority}'


def refused_scheduling(priority: int, scheduling: str) -> str:
    """The warning to log when SCHED_FIFO `priority` was asked for and `scheduling` (what
    set_fifo_scheduling returned) says it was not granted; '' when there is nothing to say."""
    if not priority or scheduling.startswith('SCHED_FIFO'):
        return ''
    return f'asked for SCHED_FIFO {priority}, running {scheduling}'


class PeriodicThread:
    """Run `tick()` every `period_s` seconds until `stop()`.

    Args:
        period_s: the period, s.
        tick: called with no arguments on the thread; an exception is passed to `on_error`
            (the thread goes on).
        name: the thread's name.
        on_error: called with the exception (default: ignore it).
        priority: SCHED_FIFO priority of the thread, 1-99; 0 = the normal scheduler.
    """

    def __init__(self, period_s: float, tick, name: str = 'periodic', on_error=None, priority: int = 0):
        if not period_s > 0:
            raise ValueError(f'period_s must be > 0, got {period_s}')
        self.period_s, self.tick, self.on_error = float(period_s), tick, on_error
        self.priority = check_priority(priority)
        self.scheduling = 'normal'  # or 'SCHED_FIFO <priority>', or why that was refused
        self.ticks = 0
        self.late_ticks = 0  # ticks that started more than one period after their slot
        self._stop = threading.Event()
        self._started = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()
        self._started.wait(1.0)

    def _set_scheduling(self) -> None:
        """On the thread: SCHED_FIFO at `priority` when asked for and permitted."""
        self.scheduling = set_fifo_scheduling(self.priority)
        self._started.set()

    def _run(self) -> None:
        self._set_scheduling()
        slot = time.monotonic()
        while not self._stop.wait(max(0.0, slot - time.monotonic())):
            now = time.monotonic()
            if now - slot > self.period_s:
                self.late_ticks += 1
                slot = now  # skip the slots missed; the next one is a period from now
            slot += self.period_s
            self.ticks += 1
            try:
                self.tick()
            except Exception as err:  # noqa: BLE001 - the stream goes on; the owner reports it
                if self.on_error is not None:
                    self.on_error(err)

    def stop(self, timeout: float = 2.0) -> None:
        """End the thread after its current tick (waits at most `timeout` s)."""
        self._stop.set()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()
