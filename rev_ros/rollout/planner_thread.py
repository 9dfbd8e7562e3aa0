"""PlannerThread: plans on a worker thread so the target stream never waits.

The node submits a request and keeps streaming the current segment; it polls for the result.
Everything that touches the policy runs on the worker thread, so a callback never waits for
a planning step:

    kind      before planning (worker)                     the result is
    'step'    -                                            appended to the stream
    'splice'  set_referring_points(points)                 spliced in after target `seq`
              ('retargeted': no plan, the next step follows the moved points)
    'reset'   reset(obs), then set_referring_points        replaces the stream

`preempt()` gives up a running 'step' (never a splice or a reset) at its next network call, so
the re-plan for a new point starts at once (RevPolicy.abort; the policy's state stays as before
the step). `configure(**attrs)` sets policy attributes (ddim_steps, tpp_every, interpolator) before the
next request; `invalidate` drops the results of requests made before it. `on_result`, when given,
is called on the worker thread as each result is ready (the node triggers a guard condition with
it, so the result is collected at once instead of at the next timer tick).
"""
import queue
import threading
import time
from dataclasses import dataclass


@dataclass
class PlanRequest:
    """One request: kind ('step', 'splice', 'reset'), observation, optional points, splice seq."""

    kind: str
    obs: object
    points: list | None = None
    seq: int | None = None
    generation: int = 0
    new: bool | None = None  # the submitter's own same-list decision for `points` (None: the distance rule)
    t: float | None = None   # when the points were seen there, s (obs.time_s's clock; the lead of moving points)


@dataclass
class PlanResult:
    """A finished request: its chunk [(pose7, opening_m), ...], the segment, the seconds it took,
    and what setting the points did ('new', 'retargeted', 'cleared', '', or 'aborted' for a
    preempted step)."""

    request: PlanRequest
    chunk: list
    segment: object
    seconds: float
    outcome: str = ''


def run_request(controller, req: PlanRequest) -> PlanResult:
    """Carry out `req` on `controller` (see the module docstring; its `seconds` are left 0)."""
    outcome = ''
    if req.kind == 'reset':
        controller.reset(req.obs)
    if req.points is not None:
        outcome = controller.set_referring_points(req.points, new=req.new, t=req.t)
    if req.kind == 'splice' and outcome != 'new':
        return PlanResult(req, [], None, 0.0, outcome)
    chunk = controller.next_chunk(req.obs)
    return PlanResult(req, chunk, controller.last_segment, 0.0, outcome)


def apply_settings(controller, settings: dict) -> None:
    """Policy attributes by name; '.controller_cfg' replaces the controller's config."""
    for name, value in settings.items():
        if name == '.controller_cfg':
            controller.cfg = value
        else:
            setattr(controller.policy, name, value)


class PlannerThread:
    """Runs PolicyController on a worker thread; one request in flight at a time.

    Args:
        controller: the PolicyController.
        on_result: called on the worker thread as each result is ready.
        info: the policy's PlannerInfo (`rev_ros.rollout.policy_loading`), for the node.
    """

    epoch = 0  # the policy never restarts in a thread (PlannerProcess counts its child processes)

    def __init__(self, controller, on_result=None, info=None):
        self.controller = controller
        self.on_result = on_result
        self.info = info
        self.lock = threading.Lock()
        self.requests = queue.Queue(maxsize=1)
        self.results = queue.Queue()
        self.busy = False
        self.generation = 0
        self._settings = {}
        self._abort = threading.Event()
        self._running_kind = None  # kind of the request being planned, None when idle
        self.thread = threading.Thread(target=self._work, name='policy_planner', daemon=True)
        self.thread.start()

    def submit(self, obs, kind: str = 'step', points=None, seq=None, new=None, t=None) -> None:
        """Ask for a plan from `obs` (see the module docstring for the kinds)."""
        self.busy = True
        self.requests.put(PlanRequest(kind, obs, None if points is None else list(points), seq, self.generation,
                                      new, t))

    def preempt(self) -> bool:
        """Give up the running request if it is a 'step' (True if one was asked to stop)."""
        if self._running_kind != 'step':
            return False
        self._abort.set()
        return True

    def configure(self, **attrs) -> None:
        """Set policy attributes before the next request runs."""
        self._settings = {**self._settings, **attrs}

    def configure_controller(self, cfg) -> None:
        """Give the controller a new ControllerConfig before the next request runs."""
        self._settings = {**self._settings, '.controller_cfg': cfg}

    @property
    def done(self) -> bool:
        """True once the policy has emitted its episode's last segment."""
        return self.controller.done

    def invalidate(self) -> None:
        """Results of requests submitted before now are dropped."""
        self.generation += 1

    def poll(self) -> PlanResult | None:
        """The result of a finished current-generation request, else None (errors re-raised; a
        preempted step has no result)."""
        try:
            result, error = self.results.get_nowait()
        except queue.Empty:
            return None
        self.busy = False
        if error is not None:
            raise error
        if result.outcome == 'aborted':
            return None
        return None if result.request.generation != self.generation else result

    def _apply_settings(self) -> None:
        settings, self._settings = self._settings, {}
        apply_settings(self.controller, settings)

    def _run(self, req: PlanRequest) -> PlanResult:
        self._apply_settings()
        return run_request(self.controller, req)

    def _work(self):
        from rev_core.policy import PlanAborted
        while True:
            req = self.requests.get()
            if req is None:
                return
            start = time.perf_counter()
            self._abort.clear()
            self._running_kind = req.kind
            if hasattr(self.controller.policy, 'abort'):
                self.controller.policy.abort = self._abort.is_set
            try:
                with self.lock:
                    result = self._run(req)
                result.seconds = time.perf_counter() - start
                self.results.put((result, None))
            except PlanAborted:
                self.results.put((PlanResult(req, [], None, time.perf_counter() - start, 'aborted'), None))
            except Exception as err:  # reported by the node, never kills the thread
                self.results.put((PlanResult(req, [], None, time.perf_counter() - start), err))
            finally:
                self._running_kind = None
            self._notify()

    def _notify(self) -> None:
        if self.on_result is None:
            return
        try:
            self.on_result()
        except Exception:  # e.g. the node's context is gone at shutdown: the timer still polls
            pass

    def stop(self, timeout: float = 5.0):
        """End the worker thread (waits for a step in progress, at most `timeout` s)."""
        try:
            self.requests.put(None, timeout=timeout)
        except queue.Full:
            pass
        self.thread.join(timeout)
