"""Node processes under fault injection over real DDS: launch, drive, stop, and check.

Used by `rev bench faults` and by test/test_fault_*.py. Every node runs as its own process in
a fresh namespace (`-r __ns:=/fault_<pid>_<n>`, all project topics are relative), writes its
output to a log file that is scanned for tracebacks, and is stopped with a signal whose exit
code is checked. The test side is one rclpy node in a private context (`Driver`).
"""
import ctypes
import itertools
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64

from rev_msgs_py import qos, topics
from rev_msgs_py.time import stamp_to_seconds
from rev_ros.arm import robot
from rev_ros.arm.motion import load_motion_limits

MODULES = {'ik_node': 'rev_ros.nodes.ik_node', 'sim_bridge_node': 'sim_bridge.node',
           'recorder_node': 'rev_ros.nodes.recorder_node', 'policy_node': 'rev_ros.nodes.policy_node',
           'target_streamer': 'rev_ros.bench._target_streamer'}
SIM_PARAMS = ('camera_hz:=2.0', 'camera_width:=32', 'camera_height:=32', 'publish_depth:=false')
# what a clean process never prints
PROBLEM_MARKERS = ('Traceback (most recent call last)', 'terminate called', "context is invalid",
                   'Unable to convert call argument', 'Segmentation fault', 'core dumped')
# every message of the command stream is checked against these (joint_ctrl_single finite differences)
RECORD_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
PR_SET_PDEATHSIG = 1  # prctl option (linux/prctl.h): signal the child when its parent dies
_NAMESPACES = itertools.count()


def fresh_namespace(tag: str = 'fault') -> str:
    """A namespace no other run of this process used."""
    return f'/{tag}_{os.getpid()}_{next(_NAMESPACES)}'


@dataclass
class NodeProcess:
    """One node process and its combined stdout / stderr log."""

    name: str
    proc: subprocess.Popen
    log_path: Path

    def output(self) -> str:
        """Everything the process printed so far."""
        return self.log_path.read_text(errors='replace') if self.log_path.exists() else ''

    def problems(self) -> list:
        """Lines with a traceback or a shutdown-race marker."""
        return [line for line in self.output().splitlines() if any(m in line for m in PROBLEM_MARKERS)]

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGINT, timeout_s: float = 20.0, send: bool = True):
        """Send `sig` (once, unless send=False) and wait; the exit code, or None when it had to be
        killed (then SIGUSR1 first, so that the log ends with every thread's stack)."""
        if send and self.alive():
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.dump_stacks()
            self.proc.kill()
            self.proc.wait()
            return None

    def dump_stacks(self, wait_s: float = 1.0) -> None:
        """Ask a running node for its threads' stacks (SIGUSR1, rev_runtime.stop_watch) into its log."""
        if self.alive():
            self.proc.send_signal(signal.SIGUSR1)
            time.sleep(wait_s)

    def kill(self) -> None:
        """SIGKILL (no clean-up at all) and reap."""
        if self.alive():
            self.proc.kill()
        self.proc.wait()


def launch(name: str, ns: str, log_dir, params=(), lean: bool = True) -> NodeProcess:
    """Start node `name` (a key of MODULES) in namespace `ns`, logging to log_dir/<name>_<n>.log.

    lean: the simulator runs a small, slow camera without depth (SIM_PARAMS), which is all the
    arm-side scenarios need; False for a stack with policy_node.
    """
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    log_path = log_dir / f'{name}{ns.replace("/", "_")}_{time.monotonic_ns()}.log'
    args = ['-r', f'__ns:={ns}']
    if name == 'sim_bridge_node' and lean:
        params = SIM_PARAMS + tuple(params)
    for p in params:
        args += ['-p', p]
    with open(log_path, 'w') as log:
        proc = subprocess.Popen([sys.executable, '-u', '-m', MODULES[name], '--ros-args', *args],
                                stdout=log, stderr=subprocess.STDOUT, preexec_fn=_stop_with_parent)
    return NodeProcess(name, proc, log_path)


def _stop_with_parent() -> None:
    """In the child before exec (Linux): SIGTERM when the bench or test process dies, so that a
    crashed scenario never leaves nodes running (and loading the machine) behind it."""
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))
    except (OSError, AttributeError):
        pass


@dataclass
class Recorded:
    """What the driver received: (receive time s, values) per stream."""

    commands: list = field(default_factory=list)   # joint_ctrl_single positions (7,)
    command_stamps: list = field(default_factory=list)  # header stamp of each command, s (ik_node's clock)
    states: list = field(default_factory=list)     # sim joint_states: (t, q (6,), qd (6,), gripper)
    state_stamps: list = field(default_factory=list)  # header stamp of each state, s (sim time with publish_clock)
    statuses: list = field(default_factory=list)   # ik_status: (t, status code, message)


class Driver:
    """The test side: publishes on a namespace's topics and records what comes back.

    Args:
        ns: namespace of the nodes.
        loopback: publish joint_states from every received command (a perfect-tracking arm
            standing in for the simulator).
    """

    def __init__(self, ns: str, loopback: bool = False):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('fault_driver', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.ns, self.loopback = ns, loopback
        self._trigger_clients = {}
        n = self.node
        self.targets = n.create_publisher(PoseStamped, f'{ns}/{topics.TARGET_POSE}', qos.COMMANDS)
        self.gripper = n.create_publisher(Float64, f'{ns}/{topics.GRIPPER_CMD}', qos.COMMANDS)
        self.states = n.create_publisher(JointState, f'{ns}/{topics.JOINT_STATES}', qos.STATE)
        self.commands = n.create_publisher(JointState, f'{ns}/{topics.JOINT_CTRL_SINGLE}', qos.COMMANDS)
        self.images = n.create_publisher(Image, f'{ns}/{topics.COLOR_IMAGE}', qos.SENSOR_DATA)
        self.infos = n.create_publisher(CameraInfo, f'{ns}/{topics.COLOR_CAMERA_INFO}', qos.SENSOR_DATA)
        self.rec = Recorded()
        self.q = robot.HOME_Q.copy()  # the loopback arm
        self.gripper_m = 0.0
        self.record_states = not loopback
        n.create_subscription(JointState, f'{ns}/{topics.JOINT_CTRL_SINGLE}', self._on_command, RECORD_ALL)
        n.create_subscription(DiagnosticStatus, f'{ns}/{topics.IK_STATUS}', self._on_status, RECORD_ALL)
        if not loopback:
            n.create_subscription(JointState, f'{ns}/{topics.JOINT_STATES}', self._on_state, RECORD_ALL)

    def _on_command(self, msg: JointState) -> None:
        pos = np.asarray(msg.position, float)
        self.rec.commands.append((time.monotonic(), pos))
        self.rec.command_stamps.append(stamp_to_seconds(msg.header.stamp))
        if self.loopback and pos.size == 7 and np.all(np.isfinite(pos)):
            self.q, self.gripper_m = pos[:6].copy(), float(pos[6])
            self.publish_state()

    def _on_state(self, msg: JointState) -> None:
        if len(msg.name) >= 7 and len(msg.position) >= 7:
            v = np.asarray(msg.velocity[:6]) if len(msg.velocity) >= 6 else np.zeros(6)
            self.rec.states.append((time.monotonic(), np.asarray(msg.position[:6]), v, msg.position[6]))
            self.rec.state_stamps.append(stamp_to_seconds(msg.header.stamp))

    def _on_status(self, msg: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in msg.values}
        self.rec.statuses.append((time.monotonic(), values.get('status', ''), msg.message))

    def publish_state(self) -> None:
        """One loopback joint state (joint1..joint6 + gripper)."""
        msg = JointState(name=list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT],
                         position=[float(v) for v in np.append(self.q, self.gripper_m)])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.states.publish(msg)

    def spin_for(self, seconds: float, every=None, period: float = 1 / 30, until=None) -> None:
        """Spin for `seconds` (or until until() holds), calling every(t) each `period` s (t since
        the start of the call)."""
        start = time.monotonic()
        next_call = start
        while (now := time.monotonic()) < start + seconds and not (until is not None and until()):
            if every is not None and now >= next_call:
                every(now - start)
                next_call += period
            self.executor.spin_once(timeout_sec=0.001)

    def lag_s(self) -> float | None:
        """How far behind the recorder is: now minus the stamp of the newest command taken, s
        (ik_node stamps with the system clock; None before the first command)."""
        stamps = self.rec.command_stamps
        return time.time() - stamps[-1] if stamps else None

    def catch_up(self, max_s: float, every=None, lag_s: float = 0.02, period: float = 1 / 30) -> float | None:
        """Spin (calling every(t) each `period` s) until the recorder has taken what the nodes
        published up to `lag_s` ago, or for at most `max_s`; returns the lag left, s.

        A starved driver takes messages late, so the receive times it records lag the nodes.
        """
        self.spin_for(max_s, every, period, until=lambda: (lag := self.lag_s()) is None or lag <= lag_s)
        return self.lag_s()

    def call_trigger(self, service: str, timeout_s: float = 10.0) -> str:
        """Call the std_srvs/Trigger `service` (full name), spinning meanwhile; the reply's
        message ('' on time-out)."""
        from std_srvs.srv import Trigger
        if service not in self._trigger_clients:
            self._trigger_clients[service] = self.node.create_client(Trigger, service)
        client = self._trigger_clients[service]
        if not client.wait_for_service(timeout_sec=timeout_s):
            return ''
        future = client.call_async(Trigger.Request())
        self.spin_for(timeout_s, until=future.done)
        return future.result().message if future.done() and future.result() is not None else ''

    def wait_for(self, condition, timeout_s: float, procs=(), poke=None) -> bool:
        """Spin until condition() holds (True) or timeout / a process exits (False)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            if any(not p.alive() for p in procs):
                return False
            if poke is not None:
                poke()
            self.spin_for(0.05)
        return bool(condition())

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


# ---- checks -------------------------------------------------------------------------------------
def command_violations(positions, rate_hz: float = 200.0, tolerance: float = 0.02) -> dict:
    """Counts of joint_ctrl_single messages outside the limits.

    Velocity and acceleration are finite differences of consecutive messages at the command rate
    (each message is one generator cycle), compared with config/motion_limits.yaml plus
    `tolerance`; positions with the URDF joint limits; the gripper opening with 0 .. 0.08 m and
    its speed with robot.GRIPPER_MAX_SPEED_M_S.

    Args:
        positions: (N, 7) commanded positions (6 joints rad, opening m), in arrival order.
        rate_hz: command rate.
        tolerance: relative tolerance on the limits.

    Returns:
        {'messages', 'nan', 'position', 'velocity', 'acceleration', 'gripper_range',
        'gripper_speed', 'peak_velocity_ratio', 'peak_acceleration_ratio', 'peak_gripper_ratio'}.
    """
    limits = load_motion_limits()
    q = np.asarray([p for p in positions if len(p) == 7], float).reshape(-1, 7)
    bad_size = len(positions) - len(q)
    finite = np.all(np.isfinite(q), axis=1)
    out = {'messages': len(positions), 'nan': int(bad_size + np.sum(~finite))}
    q = q[finite]
    dt = 1.0 / rate_hz
    arm, grip = q[:, :6], q[:, 6]
    out['position'] = int(np.sum(np.any((arm < robot.ARM_LOWER - 1e-9) | (arm > robot.ARM_UPPER + 1e-9), axis=1)))
    vel = np.diff(arm, axis=0) / dt
    acc = np.diff(vel, axis=0) / dt
    vmax, amax = np.asarray(limits.max_velocity), np.asarray(limits.max_acceleration)
    out['velocity'] = int(np.sum(np.any(np.abs(vel) > vmax * (1 + tolerance) + 1e-6, axis=1)))
    out['acceleration'] = int(np.sum(np.any(np.abs(acc) > amax * (1 + tolerance) + 1e-6, axis=1)))
    out['gripper_range'] = int(np.sum((grip < robot.GRIPPER_MIN_M - 1e-9) | (grip > robot.GRIPPER_MAX_M + 1e-9)))
    gspeed = np.abs(np.diff(grip)) / dt
    out['gripper_speed'] = int(np.sum(gspeed > robot.GRIPPER_MAX_SPEED_M_S * (1 + tolerance) + 1e-9))
    out['peak_velocity_ratio'] = float(np.max(np.abs(vel) / vmax)) if len(vel) else 0.0
    out['peak_acceleration_ratio'] = float(np.max(np.abs(acc) / amax)) if len(acc) else 0.0
    out['peak_gripper_ratio'] = float(np.max(gspeed) / robot.GRIPPER_MAX_SPEED_M_S) if len(gspeed) else 0.0
    return out


VIOLATION_KEYS = ('nan', 'position', 'velocity', 'acceleration', 'gripper_range', 'gripper_speed')


def violation_total(counts: dict) -> int:
    """Sum of the violation counts of command_violations()."""
    return sum(counts[k] for k in VIOLATION_KEYS)


def worst_violations(streams) -> dict:
    """command_violations() of the worst of several command streams (lists of (7,) positions,
    e.g. the two ik_node processes around a restart); streams of 2 messages or fewer are skipped."""
    checks = [command_violations(s) for s in streams if len(s) > 2]
    return max(checks, key=violation_total)


def stop_all(procs, sig=signal.SIGINT) -> dict:
    """Signal every process at once, then wait: {name: exit code or None (had to be killed)}."""
    for p in procs:
        if p.alive():
            p.proc.send_signal(sig)
    return {p.name: p.stop(sig, send=False) for p in procs}
