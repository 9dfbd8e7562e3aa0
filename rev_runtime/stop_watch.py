"""Bounded, diagnosable shutdown for the nodes' main(): stack dumps on SIGUSR1, a stop deadline.

A node that is asked to stop (SIGINT, SIGTERM) cleans up: stops its threads, destroys the node,
shuts rclpy down. Should any of that hang (a lock, a DDS call that never returns), the process
would otherwise stay until kill -9, and say nothing. Two tools from the standard library's
`faulthandler`, which work from C, so also while the main thread is stuck inside a C call:

- `enable_stack_dumps()`: `kill -USR1 <pid>` prints the Python stack of every thread to stderr
  (the node goes on running).
- `arm_stop_deadline(timeout_s)`: called when the stop is requested; if the process is still
  there `timeout_s` later, the stacks are printed (after a line `Timeout (0:00:15)!`) and the
  process exits with code 1. `disarm_stop_deadline()` once the clean-up is done.

Example::

    enable_stack_dumps()
    ...                          # on SIGINT:
    arm_stop_deadline(15.0)
    clean_up()
    disarm_stop_deadline()
"""
import faulthandler
import signal
import sys
import threading

STOP_DEADLINE_S = 15.0  # clean-up normally takes well under 2 s; a stopped thread is joined for 5 s at most


def enable_stack_dumps(sig=getattr(signal, 'SIGUSR1', None)) -> bool:
    """Print every thread's Python stack to stderr on `sig` (default SIGUSR1). False where the
    platform has no such signal."""
    if sig is None:
        return False
    faulthandler.register(sig, file=sys.stderr, all_threads=True)
    return True


def arm_stop_deadline(timeout_s: float = STOP_DEADLINE_S) -> None:
    """Exit with code 1, after printing every thread's stack, unless disarmed within `timeout_s`
    s. None or <= 0 disarms instead (no deadline)."""
    if timeout_s is None or timeout_s <= 0:
        faulthandler.cancel_dump_traceback_later()
        return
    faulthandler.dump_traceback_later(float(timeout_s), exit=True, file=sys.stderr)


def disarm_stop_deadline() -> None:
    """Cancel a pending `arm_stop_deadline` (the clean-up finished)."""
    faulthandler.cancel_dump_traceback_later()


class StopRequest:
    """SIGINT / SIGTERM handler that only sets `event` (the spin loop polls it) and, at the first
    signal, arms the stop deadline (`deadline_s`; None or <= 0: none).

    It stays installed until the process ends, so a second Ctrl-C during the shutdown does not
    interrupt the clean-up. Installed only from the main thread (Python's rule for handlers).
    """

    def __init__(self, deadline_s: float = STOP_DEADLINE_S):
        self.event = threading.Event()
        self.deadline_s = deadline_s
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, self._on_signal)

    def _on_signal(self, _signum, _frame) -> None:
        if not self.event.is_set():
            arm_stop_deadline(self.deadline_s)
        self.event.set()
