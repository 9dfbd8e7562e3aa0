"""PlannerProcess: PlannerThread's interface, with the policy in a child process.

policy_node streams targets at 30 Hz from its executor while the policy plans. With the
planner on a thread of the node's own process the two share one interpreter lock: every
callback of the executor (joint states, images, the stream's timer) waits for the planning
thread to let go of it, several ms each time, and on this 2-core machine the 30 Hz timer
fell behind by up to 470 ms while a re-plan ran (README, `rev bench referring`). In a child
process the policy has its own interpreter; the node's process never imports torch.

The child is `python -m rev_ros.rollout.planner_process FD ABORT_FD`, started in its own
session (a terminal's Ctrl-C reaches only the node, which stops it). It talks pickles over a
socket pair:

    node -> child                               child -> node
    PolicySpec                                  ('ready', PlannerInfo) | ('error', kind, text)
    ('settings', {name: value})                 -
    ('plan', id, PlanRequest)                   ('anchors', id, anchors, ks)  (early, optional)
                                                ('result', id, chunk, segment, s, outcome, error, done)
    None (or the socket closing): exit          -

A preempt writes the running request's id to a pipe the policy polls before every network
call (RevPolicy.abort). If the child dies (killed, out of memory) the request in flight fails
with the reason, a new child is started and `epoch` counts it: the node restarts its episode,
since the policy's state died with the old child.
"""
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import types
from dataclasses import fields, is_dataclass
from multiprocessing.connection import Connection

from rev_ros.rollout.planner_thread import PlanRequest, PlanResult

START_TIMEOUT_S = 180.0   # torch import + checkpoint + tracing; minutes on a loaded machine at worst
RESPAWN_DELAY_S = 1.0     # a child that dies at once is not restarted in a tight loop
ID = struct.Struct('<q')


class PlanningError(RuntimeError):
    """A request failed in the planner process (the text says how)."""


class PlannerProcess:
    """Runs a PolicyController (built from a PolicySpec) in a child process; one request in flight.

    Args:
        spec: rev_ros.rollout.policy_loading.PolicySpec.
        on_result: called (on a reader thread) as each result is ready.
        on_anchors: called (on the reader thread) with (anchors (N1, 8), ks) when the policy's
            global head is done, before the result.
        start_timeout_s: how long the first child may take to load (then RuntimeError).

    Raises (on construction): rev_core.checkpoint.CheckpointError for an unusable checkpoint,
    ValueError for bad settings, PlanningError when the child could not start.
    """

    def __init__(self, spec, on_result=None, on_anchors=None, start_timeout_s: float = START_TIMEOUT_S):
        self.spec, self.on_result, self.on_anchors = spec, on_result, on_anchors
        self.start_timeout_s = float(start_timeout_s)
        self.busy, self.generation, self.epoch, self.done = False, 0, 0, False
        self.info = None
        self._lock = threading.Lock()
        # a send and the close of its connection never overlap: a close in the middle of a send
        # could free the descriptor for the next child's socket while the send still writes to it
        self._send_lock = threading.Lock()
        self._results = []
        self._settings = {}          # settings not yet sent
        self._sent_settings = {}     # every setting sent so far (a new child gets them all)
        self._inflight = None   # (id, PlanRequest) of the request being planned
        self._next_id = 0
        self._stopping = False
        self._proc = self._conn = self._abort_w = None
        self.info = self._start()
        self._reader = threading.Thread(target=self._read, name='policy_planner_reader', daemon=True)
        self._reader.start()

    # ---- the node's side (its executor thread) ---------------------------------------------
    def submit(self, obs, kind: str = 'step', points=None, seq=None, new=None, t=None) -> None:
        """Ask for a plan from `obs` (kinds as PlannerThread.submit)."""
        req = PlanRequest(kind, obs, None if points is None else list(points), seq, self.generation, new, t)
        with self._lock:
            self.busy = True
            if kind == 'reset':
                self.done = False  # as the controller's reset makes it (also when this request fails)
            self._next_id += 1
            self._inflight = (self._next_id, req)
            conn = self._conn
            settings, self._settings = (self._settings, {}) if conn is not None else ({}, self._settings)
        if conn is None:  # a child is being started: the request fails once it is up (_replace_dead_child)
            return
        try:
            with self._send_lock:
                if conn is not self._conn:  # closed since: the request fails with the dead child
                    raise OSError('the planner connection was closed')
                if settings:
                    conn.send(('settings', settings))
                    self._sent_settings.update(settings)
                conn.send(('plan', self._next_id, req))
        except (OSError, ValueError):  # the child just died: the reader reports it and starts a new one
            self._settings = {**settings, **self._settings}

    def preempt(self) -> bool:
        """Give up the running request if it is a 'step' (True if one was asked to stop)."""
        inflight = self._inflight
        if inflight is None or inflight[1].kind != 'step':
            return False
        with self._send_lock:
            if self._abort_w is None:
                return False
            try:
                os.write(self._abort_w, ID.pack(inflight[0]))
            except OSError:
                return False
        return True

    def configure(self, **attrs) -> None:
        """Set policy attributes before the next request runs."""
        self._settings = {**self._settings, **attrs}

    def configure_controller(self, cfg) -> None:
        """Give the controller a new ControllerConfig before the next request runs."""
        self._settings = {**self._settings, '.controller_cfg': cfg}

    def invalidate(self) -> None:
        """Results of requests submitted before now are dropped."""
        self.generation += 1

    def poll(self) -> PlanResult | None:
        """The result of a finished current-generation request, else None (errors re-raised; a
        preempted step has no result)."""
        with self._lock:
            if not self._results:
                return None
            result, error = self._results.pop(0)
            self.busy = bool(self._results) or self._inflight is not None
        if error is not None:
            raise error
        if result.outcome == 'aborted':
            return None
        return None if result.request.generation != self.generation else result

    def stop(self, timeout: float = 5.0) -> None:
        """End the child (waits for a step in progress, at most `timeout` s, then kills it)."""
        self._stopping = True
        proc, conn = self._proc, self._conn
        if conn is not None:
            try:
                with self._send_lock:
                    conn.send(None)
            except (OSError, ValueError):
                pass
        if proc is not None:
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(1.0)
        self._close()
        if self._reader.is_alive() and self._reader is not threading.current_thread():
            self._reader.join(timeout)

    @property
    def pid(self) -> int | None:
        """The child's process id (None between a death and its restart)."""
        return None if self._proc is None else self._proc.pid

    # ---- the child's lifecycle ------------------------------------------------------------
    def _start(self):
        """Start a child, hand it the spec and wait for its PlannerInfo (raises on failure)."""
        ours, theirs = socket.socketpair()
        abort_r, abort_w = os.pipe()
        env = {**os.environ, 'OMP_NUM_THREADS': os.environ.get('OMP_NUM_THREADS', '1')}
        try:
            proc = subprocess.Popen([sys.executable, '-m', 'rev_ros.rollout.planner_process',
                                     str(theirs.fileno()), str(abort_r)],
                                    pass_fds=(theirs.fileno(), abort_r), stdin=subprocess.DEVNULL,
                                    start_new_session=True, env=env)
        finally:
            theirs.close()
            os.close(abort_r)
        conn = Connection(ours.detach())
        try:
            conn.send(self.spec)
            reply = conn.recv() if conn.poll(self.start_timeout_s) else ('error', 'timeout', (
                f'no answer in {self.start_timeout_s:.0f} s'))
        except (EOFError, OSError) as err:
            reply = ('error', 'died', f'exited before it was ready ({err or proc.poll()})')
        if reply[0] != 'ready':
            conn.close()
            os.close(abort_w)
            if proc.poll() is None:
                proc.kill()
            proc.wait(5.0)
            raise _startup_error(reply[1], reply[2])
        if self._sent_settings:  # a new child after a death: the live parameter changes made before it
            conn.send(('settings', dict(self._sent_settings)))
        self._proc, self._conn, self._abort_w = proc, conn, abort_w
        return reply[1]

    def _close(self) -> None:
        with self._send_lock:  # the child is dead or told to stop: a send in progress fails fast
            conn, abort_w, self._conn, self._abort_w = self._conn, self._abort_w, None, None
            if conn is not None:
                conn.close()
            if abort_w is not None:
                os.close(abort_w)

    def _read(self) -> None:
        """Reader thread: results and early anchors; a dead child is reported and replaced."""
        while not self._stopping:
            conn = self._conn
            try:
                msg = conn.recv()
            except (EOFError, OSError, AttributeError):
                if self._stopping:
                    return
                self._replace_dead_child()
                continue
            self._dispatch(msg)

    def _dispatch(self, msg) -> None:
        if msg[0] == 'anchors':
            _, req_id, anchors, ks = msg
            inflight = self._inflight
            if self.on_anchors is not None and inflight is not None and inflight[0] == req_id \
                    and inflight[1].generation == self.generation:
                self.on_anchors(anchors, ks)
        elif msg[0] == 'result':
            _, req_id, chunk, segment, seconds, outcome, error, done = msg
            inflight = self._inflight
            if inflight is None or inflight[0] != req_id:
                return
            self.done = bool(done)
            self._finish(req_id, PlanResult(inflight[1], chunk, segment, seconds, outcome),
                         None if error is None else PlanningError(error))

    def _finish(self, req_id: int, result: PlanResult, error) -> None:
        with self._lock:
            if self._inflight is not None and self._inflight[0] == req_id:
                self._inflight = None
            self._results.append((result, error))
        if self.on_result is not None:
            try:
                self.on_result()
            except Exception:  # noqa: BLE001 - e.g. the node's context is gone at shutdown
                pass

    def _replace_dead_child(self) -> None:
        """Fail the request in flight with the child's exit code, then start a new child."""
        proc = self._proc
        code = None
        if proc is not None:
            try:
                code = proc.wait(2.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait(2.0)
        with self._lock:
            self._close()
            self._proc = None
            inflight = self._inflight
        if inflight is not None:
            self._finish(inflight[0], PlanResult(inflight[1], [], None, 0.0),
                         PlanningError(f'the planner process exited (code {code}); restarting it'))
        print(f'[policy_node] the planner process exited (code {code}); starting a new one',
              file=sys.stderr, flush=True)
        while not self._stopping:
            time.sleep(RESPAWN_DELAY_S)
            try:
                self.info = self._start()
            except Exception as err:  # noqa: BLE001 - try again; the node reports the failed requests
                print(f'[policy_node] planner process restart failed: {err}', file=sys.stderr, flush=True)
                continue
            self.done = False
            self.epoch += 1
            inflight = self._inflight  # submitted while the child was starting: its state is gone
            if inflight is not None:
                self._finish(inflight[0], PlanResult(inflight[1], [], None, 0.0),
                             PlanningError('the planner process was restarted; the request was dropped'))
            return


def _startup_error(kind: str, text: str) -> Exception:
    if kind == 'CheckpointError':
        from rev_core.checkpoint import CheckpointError
        return CheckpointError(text)
    if kind in ('ValueError', 'FileNotFoundError'):
        return ValueError(text)
    return PlanningError(f'the planner process could not start: {text}')


# ---- the child ----------------------------------------------------------------------------
class _AbortWatch:
    """RevPolicy.abort of the child: True when the node asked to give up request `current`."""

    def __init__(self, fd: int):
        self.fd, self.current, self.asked = fd, 0, 0
        os.set_blocking(fd, False)

    def __call__(self) -> bool:
        try:
            data = os.read(self.fd, 4096)
        except BlockingIOError:
            data = b''
        for (req_id,) in ID.iter_unpack(data[:len(data) - len(data) % ID.size]):
            self.asked = max(self.asked, req_id)
        return self.asked == self.current


def _plain(segment):
    """A Segment as a SimpleNamespace (unpickling it needs no torch on the node's side)."""
    if segment is None or not is_dataclass(segment):
        return segment
    return types.SimpleNamespace(**{f.name: getattr(segment, f.name) for f in fields(segment)})


def _serve(conn: Connection, abort: _AbortWatch) -> int:
    from rev_core.policy import PlanAborted
    from rev_ros.rollout.planner_thread import apply_settings, run_request
    from rev_ros.rollout.policy_loading import build_controller
    spec = conn.recv()
    try:
        controller, info = build_controller(spec)
    except Exception as err:  # noqa: BLE001 - the node prints it in one line
        conn.send(('error', type(err).__name__, str(err)))
        return 0
    policy = controller.policy
    if hasattr(policy, 'abort'):
        policy.abort = abort
    urgency = _Urgency(spec.priority, spec.priority_scope, spec.nice)
    if hasattr(policy, 'on_anchors'):
        def on_anchors(anchors, ks):
            conn.send(('anchors', abort.current, anchors, ks))
            urgency.end()  # the reaction is out: the local head plans on the normal scheduler
        policy.on_anchors = on_anchors
    conn.send(('ready', info))
    while True:
        msg = conn.recv()
        if msg is None:
            return 0
        if msg[0] == 'settings':
            apply_settings(controller, msg[1])
            continue
        _, req_id, req = msg
        abort.current = req_id
        start, error, result = time.perf_counter(), None, None
        try:
            if req.kind == 'splice' or (req.kind == 'reset' and req.points):
                urgency.begin()
            result = run_request(controller, req)
        except PlanAborted:
            result = PlanResult(req, [], None, 0.0, 'aborted')
        except Exception as err:  # noqa: BLE001 - reported by the node, never ends the child
            error = repr(err)
        finally:
            urgency.end()
        seconds = time.perf_counter() - start
        chunk, segment, outcome = ([], None, '') if result is None else (result.chunk, result.segment, result.outcome)
        conn.send(('result', req_id, chunk, _plain(segment), seconds, outcome, error, controller.done))


class _Urgency:
    """The planning thread's scheduling: SCHED_FIFO `priority` and/or CFS `nice` (0 and 0: the
    normal scheduler at nice 0 throughout). Scope 'all': from start-up on. Scope 'reaction':
    only from begin() (a plan for new points) to end() (its anchors are out, or the plan is
    over), so that every other plan leaves the other nodes' normal-scheduler threads (their DDS
    receivers) alone. A refused priority or nice is said once, here, and never asked for again."""

    def __init__(self, priority: int, scope: str, nice: int = 0):
        self.scoped = scope == 'reaction'
        granted = _plan_with_priority(priority)
        self.priority = int(priority) if granted and self.scoped else 0
        self.nice = _CfsNice(nice)
        self.on = bool(self.priority)
        if self.scoped:
            self.end()  # wait for requests on the normal scheduler at nice 0
        else:
            self.nice.apply()  # kept for good, as the SCHED_FIFO priority: begin() and end() do nothing

    def begin(self) -> None:
        if not self.scoped:
            return
        self.nice.apply()
        if self.priority and not self.on:
            from rev_ros.rollout.periodic import set_fifo_scheduling
            self.on = set_fifo_scheduling(self.priority).startswith('SCHED_FIFO')

    def end(self) -> None:
        if not self.scoped:
            return
        if self.on:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            self.on = False
        self.nice.restore()


AUTOGROUP = '/proc/self/autogroup'


class _CfsNice:
    """A nice value (-20..0) for the planning thread on the normal (CFS) scheduler: a larger
    share of the CPU while it is set, without taking the CPU from anyone outright as SCHED_FIFO
    does. The thread's own nice, and, where the kernel groups tasks by session (autogroup: each
    node started in its own session, as `rev demo` does, competes as one group, and a thread's
    nice counts only inside its group), the planner process's group's nice too. apply() sets it,
    restore() goes back to 0; lowering a nice needs root or an RLIMIT_NICE, so it is tried once
    at start-up and a refusal is said there (then `value` is 0 and nothing is asked again)."""

    def __init__(self, value: int):
        self.value, self.applied, self.group_boosted = int(value), False, False
        self.tid = threading.get_native_id()
        self.autogroup = self.value < 0 and _autogroup_enabled()
        if self.value:
            try:
                self.apply(strict=True)
            except OSError as err:
                print(f'[policy_node] planner process: asked for nice {self.value}, running at nice 0 '
                      f'({err.strerror or err})', file=sys.stderr, flush=True)
                self.value = 0
            self.restore()

    def apply(self, strict: bool = False) -> None:
        """Set the nice (a refusal raises OSError with `strict`, else leaves it as it is)."""
        if not self.value or self.applied:
            return
        try:
            os.setpriority(os.PRIO_PROCESS, self.tid, self.value)
            self.applied = True
            if self.autogroup:
                _write_autogroup_nice(self.value)
                self.group_boosted = True
        except OSError:
            if strict:
                raise

    def restore(self) -> None:
        """Back to nice 0 (raising a nice is always allowed; the group's write may be refused
        for a moment, at most 10 a second without CAP_SYS_ADMIN: then the next call retries)."""
        if self.applied:
            os.setpriority(os.PRIO_PROCESS, self.tid, 0)
            self.applied = False
        if self.group_boosted:
            try:
                _write_autogroup_nice(0)
                self.group_boosted = False
            except OSError:
                pass


def _autogroup_enabled() -> bool:
    try:
        with open('/proc/sys/kernel/sched_autogroup_enabled') as f:
            return f.read().strip() == '1' and os.path.exists(AUTOGROUP)
    except OSError:
        return False


def _write_autogroup_nice(value: int) -> None:
    with open(AUTOGROUP, 'w') as f:
        f.write(str(int(value)))


def _plan_with_priority(priority: int) -> bool:
    """Put this (the planning) thread under SCHED_FIFO `priority` (0: leave it); say so when
    refused. Returns True when it runs under SCHED_FIFO now."""
    from rev_ros.rollout.periodic import refused_scheduling, set_fifo_scheduling
    scheduling = set_fifo_scheduling(priority)
    refused = refused_scheduling(priority, scheduling)
    if refused:
        print(f'[policy_node] planner process: {refused}', file=sys.stderr, flush=True)
    return scheduling.startswith('SCHED_FIFO')


def child_main(argv) -> int:
    """Entry of the child: serve the node until it says stop or goes away (always exit 0)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the node stops us; a Ctrl-C is the node's
    conn = Connection(int(argv[0]))
    try:
        return _serve(conn, _AbortWatch(int(argv[1])))
    except (EOFError, OSError, KeyboardInterrupt):  # the node is gone
        return 0


if __name__ == '__main__':
    raise SystemExit(child_main(sys.argv[1:]))
