"""policy_node's target stream, played by a StreamPlayer in a child process or on a thread.

`StreamProcess` (the default, `stream:=process`) runs the player in `python -m
rev_ros.nodes.stream_process FD`: a small rclpy node `<policy node>_stream` in the policy
node's namespace that publishes the target and gripper topics (the names the policy node
resolved, remappings included) at the control rate, on a thread of its own (SCHED_FIFO at
`priority` when permitted). It shares no interpreter lock with the policy node, whose executor
thread holds the lock for milliseconds at a time and may be descheduled while holding it.
`StreamThread` (`stream:=thread`) plays on a thread of the policy node's own process.

Both take the player's commands through `send` (rev_ros.rollout.stream_player) and report what
was streamed (`last_seq`, `streamed`, `dry_ticks`). The child reports after every tick that
streamed something or ran dry, exits when its socket closes (the node stopped or died), and
is restarted when it dies: the node replays its queue to the new one (`on_restart`).

    node -> child                              child -> node
    StreamSpec                                 ('ready', scheduling)
    a StreamPlayer command                     ('streamed', last_seq, streamed, dry_ticks)
    None (or the socket closing): exit
"""
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection

from rev_ros.rollout.periodic import PeriodicThread, set_fifo_scheduling
from rev_ros.rollout.stream_player import StreamPlayer

START_TIMEOUT_S = 60.0
RESPAWN_DELAY_S = 0.5
SEND_TIMEOUT_S = 0.5  # a child that reads no command for this long is hung: it is killed and replaced
HUNG_S = 1.0          # a child that should be streaming and reports nothing for this long is killed too
STICKY = ('open', 'expecting', 'follow', 'hold', 'reach')  # commands whose last value a new child gets


@dataclass
class StreamSpec:
    """What the child needs: its node name and namespace, the resolved topic names, the frame
    of the targets, the period (s), the SCHED_FIFO priority (0: normal) and use_sim_time."""

    node_name: str
    namespace: str
    target_topic: str
    gripper_topic: str
    frame_id: str
    period_s: float
    priority: int = 0
    use_sim_time: bool = False


class StreamThread:
    """The player on a thread of this process; `publish(pose7, opening_m)` sends a target."""

    def __init__(self, period_s: float, publish, priority: int = 0, on_error=None):
        self.player = StreamPlayer()
        self._lock = threading.Lock()
        self._publish = publish
        self.on_restart = None
        self._thread = PeriodicThread(period_s, self._tick, name='policy_target_stream', on_error=on_error,
                                      priority=priority)
        self.scheduling = self._thread.scheduling

    def send(self, command) -> None:
        with self._lock:
            self.player.apply(command)

    def _tick(self) -> None:
        with self._lock:
            out = self.player.next(time.monotonic())
        if out is not None:
            self._publish(*out)

    @property
    def last_seq(self) -> int:
        return self.player.last_seq

    @property
    def streamed(self) -> int:
        return self.player.streamed

    @property
    def dry_ticks(self) -> int:
        return self.player.dry_ticks

    def check(self, streaming: bool) -> None:
        """Nothing to check: the thread is this process's."""

    def stop(self) -> None:
        self._thread.stop()


class StreamProcess:
    """The player in a child process (module docstring).

    Args:
        spec: StreamSpec.
        on_restart: called (on the reader thread) once a child that died was replaced; returns
            the commands that refill the new one's queue.
        on_report: called (on the reader thread) after each report of the child, so that the
            node learns at once what went out (its queue length decides when to plan next).
    """

    def __init__(self, spec: StreamSpec, on_restart=None, on_report=None):
        self.spec, self.on_restart, self.on_report = spec, on_restart, on_report
        self.last_seq, self.streamed, self.dry_ticks = -1, 0, 0
        self.restarts = 0
        self._send_lock = threading.Lock()
        self._sticky = {}
        self._stopping = False
        self._last_report = time.monotonic()
        self._proc, self._conn, self.scheduling = self._start()
        self._reader = threading.Thread(target=self._read, name='policy_stream_reader', daemon=True)
        self._reader.start()

    def send(self, command) -> None:
        """Hand the child a player command (dropped while a dead child is being replaced). A
        send that cannot go out within SEND_TIMEOUT_S (the child stopped reading: hung, or
        stopped by a signal) kills the child; the reader then starts a new one."""
        if command[0] in STICKY:
            self._sticky[command[0]] = command
        with self._send_lock:
            conn = self._conn
            if conn is None:
                return
            try:
                conn.send(command)
            except (OSError, ValueError):  # dead (the reader replaces it) or hung (killed here)
                if not self._stopping and self._proc is not None and self._proc.poll() is None:
                    self._proc.kill()

    def _start(self):
        ours, theirs = socket.socketpair()
        ours.setsockopt(socket.SOL_SOCKET, socket.SO_SNDTIMEO, struct.pack('ll', 0, int(SEND_TIMEOUT_S * 1e6)))
        try:
            proc = subprocess.Popen([sys.executable, '-m', 'rev_ros.nodes.stream_process', str(theirs.fileno())],
                                    pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL, start_new_session=True)
        finally:
            theirs.close()
        conn = Connection(ours.detach())
        try:
            conn.send(self.spec)
            reply = conn.recv() if conn.poll(START_TIMEOUT_S) else ('error', f'no answer in {START_TIMEOUT_S:.0f} s')
        except (EOFError, OSError) as err:
            reply = ('error', f'exited before it was ready ({err or proc.poll()})')
        if reply[0] != 'ready':
            conn.close()
            if proc.poll() is None:
                proc.kill()
            proc.wait(5.0)
            raise RuntimeError(f'the target stream process could not start: {reply[1]}')
        return proc, conn, reply[1]

    def _read(self) -> None:
        while not self._stopping:
            try:
                msg = self._conn.recv()
            except (EOFError, OSError, AttributeError):
                if self._stopping:
                    return
                self._replace_dead_child()
                continue
            if msg[0] == 'streamed':
                _, self.last_seq, self.streamed, self.dry_ticks = msg
                self._last_report = time.monotonic()
                if self.on_report is not None:
                    try:
                        self.on_report()
                    except Exception as err:  # noqa: BLE001 - the reader goes on; the node reports its own errors
                        print(f'[policy_node] stream report: {err!r}', file=sys.stderr, flush=True)

    def _replace_dead_child(self) -> None:
        with self._send_lock:
            conn, self._conn = self._conn, None
        if conn is not None:
            conn.close()
        code = self._proc.poll() if self._proc is not None else None
        print(f'[policy_node] the target stream process exited (code {code}); starting a new one',
              file=sys.stderr, flush=True)
        while not self._stopping:
            time.sleep(RESPAWN_DELAY_S)
            try:
                proc, conn, _ = self._start()
            except RuntimeError as err:
                print(f'[policy_node] {err}', file=sys.stderr, flush=True)
                continue
            self._proc, self.last_seq = proc, -1
            refill = self.on_restart() if self.on_restart is not None else []
            with self._send_lock:
                self._conn = conn
            for command in [*self._sticky.values(), *refill]:
                self.send(command)
            self.restarts += 1
            return

    def check(self, streaming: bool) -> None:
        """Called at the control rate with `streaming` True while the child should publish a
        target every tick: one that has reported nothing for HUNG_S is killed (then replaced)."""
        now = time.monotonic()
        if not streaming:
            self._last_report = now
        elif now - self._last_report > HUNG_S and self._proc is not None and self._proc.poll() is None:
            print(f'[policy_node] the target stream process reported nothing for {HUNG_S:.1f} s: killing it',
                  file=sys.stderr, flush=True)
            self._proc.kill()
            self._last_report = now

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def stop(self, timeout: float = 3.0) -> None:
        """Tell the child to stop (it is killed after `timeout` s)."""
        self._stopping = True
        with self._send_lock:
            conn, self._conn = self._conn, None
        if conn is not None:
            try:
                conn.send(None)
            except (OSError, ValueError):
                pass
        if self._proc is not None:
            try:
                self._proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(1.0)
        if conn is not None:
            conn.close()


# ---- the child ----------------------------------------------------------------------------
def _child(fd: int) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the node stops it (or its socket closes)
    conn = Connection(fd)
    spec = conn.recv()
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64
    from rev_msgs_py import qos
    from rev_msgs_py.geometry import pose7_to_pose_stamped
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(spec.node_name, namespace=spec.namespace, context=context,
                             start_parameter_services=False,
                             parameter_overrides=[Parameter('use_sim_time', value=spec.use_sim_time)])
    target_pub = node.create_publisher(PoseStamped, spec.target_topic, qos.COMMANDS)
    gripper_pub = node.create_publisher(Float64, spec.gripper_topic, qos.COMMANDS)
    player, lock = StreamPlayer(), threading.Lock()
    reported = [(player.last_seq, player.streamed, player.dry_ticks)]  # the node knows the start

    parent = os.getppid()

    def tick():
        if os.getppid() != parent:  # the node is gone (kill -9): its socket may not be closed yet
            return
        with lock:
            out = player.next(time.monotonic())
            state = (player.last_seq, player.streamed, player.dry_ticks)
        if out is not None:
            stamp = node.get_clock().now().to_msg()
            target_pub.publish(pose7_to_pose_stamped(out[0], spec.frame_id, stamp))
            gripper_pub.publish(Float64(data=float(out[1])))
        if state != reported[0]:
            reported[0] = state
            conn.send(('streamed', *state))

    def on_error(err):
        print(f'[policy_node_stream] tick failed: {err!r}', file=sys.stderr, flush=True)

    thread = PeriodicThread(spec.period_s, tick, name='target_stream', on_error=on_error, priority=spec.priority)
    # this thread applies the node's commands under the player's lock, which the tick waits for:
    # on the normal scheduler a planner under SCHED_FIFO preempted it there and the tick slipped
    # (a 54 ms gap by stamps with planner_priority:=20, rev bench referring); so it runs at the
    # tick's priority too (its work is short: a command, then back to waiting on the socket)
    set_fifo_scheduling(spec.priority)
    conn.send(('ready', thread.scheduling))
    try:
        while True:
            command = conn.recv()
            if command is None:
                break
            with lock:
                player.apply(command)
    except (EOFError, OSError):
        pass  # the node is gone
    finally:
        thread.stop()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return 0


if __name__ == '__main__':
    raise SystemExit(_child(int(sys.argv[1])))
