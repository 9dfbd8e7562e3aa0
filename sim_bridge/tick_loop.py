"""TickLoop: several fixed-rate jobs on one thread, off the rclpy executor.

sim_bridge_node steps its physics (120 ticks a second by default) and publishes the arm's state
(200 Hz) here rather than from executor timers: an rclpy executor wake-up costs the process a
few hundred microseconds of Python (`rev bench executor`), a sleeping thread's a few tens, and
on the 2-core machine those 320 wake-ups a second were CPU the policy's planner waited for.

Each job runs on its own grid (due, due + period, ...; the period is read again after every
run, so a live rate change takes effect at the next one); a job that comes late runs once at
once and its missed slots are skipped, never run in a burst. An exception in a job goes to
`on_error` and the loop goes on.
"""
import threading
import time


class TickLoop:
    """Run jobs {name: (period_s(), tick())} on a daemon thread until `stop()`.

    Args:
        jobs: name -> (a function giving the period in s, the function to call).
        on_error: called with (name, exception) when a tick raises.
        name: the thread's name.
    """

    def __init__(self, jobs: dict, on_error=None, name: str = 'tick_loop'):
        self.jobs = dict(jobs)
        self.on_error = on_error
        self.ticks = {job: 0 for job in self.jobs}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        start = time.monotonic()
        due = {job: start + period() for job, (period, _) in self.jobs.items()}
        while True:
            job = min(due, key=due.get)
            if self._stop.wait(max(0.0, due[job] - time.monotonic())):
                return
            period, tick = self.jobs[job]
            try:
                tick()
            except Exception as err:  # noqa: BLE001 - the loop goes on; the owner reports it
                if self.on_error is not None:
                    self.on_error(job, err)
            self.ticks[job] += 1
            now, step = time.monotonic(), period()
            due[job] += step
            if due[job] < now:  # late: skip the missed slots
                due[job] = now + step

    def stop(self, timeout: float = 2.0) -> None:
        """End the thread after its current tick (waits at most `timeout` s)."""
        self._stop.set()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()
