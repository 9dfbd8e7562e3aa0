"""PlannerThread: plans the next segment on a worker thread so the target stream never waits.

The node (or any caller) submits an observation, keeps streaming the current segment, and
polls for the result; `invalidate` drops results of requests made before a re-plan.
"""
import queue
import threading
import time


class PlannerThread:
    """Runs PolicyController.next_chunk on a worker thread; one request in flight at a time."""

    def __init__(self, controller):
        self.controller = controller
        self.lock = threading.Lock()
        self.requests = queue.Queue(maxsize=1)
        self.results = queue.Queue()
        self.busy = False
        self.generation = 0
        self.thread = threading.Thread(target=self._work, daemon=True)
        self.thread.start()

    def submit(self, obs) -> None:
        """Ask for the next segment planned from `obs`."""
        self.busy = True
        self.requests.put((self.generation, obs))

    def invalidate(self) -> None:
        """Results of requests submitted before now are dropped."""
        self.generation += 1

    def poll(self):
        """(chunk, segment, seconds) of a finished current-generation request, else None."""
        try:
            generation, chunk, segment, seconds, error = self.results.get_nowait()
        except queue.Empty:
            return None
        self.busy = False
        if error is not None:
            raise error
        return None if generation != self.generation else (chunk, segment, seconds)

    def _work(self):
        while True:
            generation, obs = self.requests.get()
            if obs is None:
                return
            start = time.perf_counter()
            try:
                with self.lock:
                    chunk = self.controller.next_chunk(obs)
                    segment = self.controller.last_segment
                self.results.put((generation, chunk, segment, time.perf_counter() - start, None))
            except Exception as err:  # reported by the node, never kills the thread
                self.results.put((generation, [], None, time.perf_counter() - start, err))

    def stop(self):
        """End the worker thread."""
        self.requests.put((0, None))
