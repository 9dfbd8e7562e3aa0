"""Referring over the real nodes: reaction to new points, stream gaps, closest approach.

Starts sim_bridge_node, ik_node and policy_node over DDS (as `rev demo` does) and publishes
`--points` new referring points (feasible via points of the scene, each more than 6 cm from
the one before, so every one is a *new* point), `--per-episode` per episode (then /sim/reset +
/rev/reset); with `--procedure reset`, each one 0.6-1.8 s after a /sim/reset + /rev/reset of
its own (rev_ros.bench._referring_procedures). For every point it measures, in this process (DDS delivery included):

* publish -> the first rev/anchors containing the point (within 1 mm), split at policy_node's
  stamp of the message and at its reception in this process's middleware,
* publish -> the first rev/target_pose of the new plan (the target after the splice target,
  whose pose is the new plan's anchor 0),
* the longest gap between two rev/target_pose messages while the point is active, three ways:
  by their reception in this process's middleware (DDS `received_timestamp`: the stream as any
  subscriber gets it), by arrival in this process's Python callback (adds the probe's own
  executor delay) and by their header stamps (the publishing side: policy_node's stream process),
* the executed closest approach (end_pose of the sim bridge, sampled at `--tcp-hz`, 50 Hz: the
  distance is taken to the path between samples; the nodes under test get their joint states
  at 200 Hz as always, only this observer reads end_pose) before the next point, which is
  published `--settle` s after the policy reports the point passed (its anchor target
  streamed); the commanded closest approach and the rev/ik_status words are kept per point,

and counts stale stops: each time rev/ik_status turns to `stale_target_stopping` (ik_node
braking for want of targets; the holding reports after it are not counted). Targets (on an idle machine):
anchors p95 <= 100 ms, gap <= 50 ms, executed within 5 cm in >= 98% and 1 cm in >= 90%.
"""
import json
import os
import time
from pathlib import Path

import numpy as np

from rev_ros.bench import _referring_procedures as procedures


def add_arguments(parser) -> None:
    """Options of `rev bench referring`."""
    parser.add_argument('--task', default='pick_place')
    parser.add_argument('--seed', type=int, default=1000, help='scene seed of the sim bridge')
    parser.add_argument('--points', type=int, default=50, help='new referring points measured')
    parser.add_argument('--per-episode', type=int, default=5, help='points per episode before a reset')
    parser.add_argument('--settle', type=float, default=1.5,
                        help='s after a point is passed (its anchor streamed) before the next one')
    parser.add_argument('--point-timeout', type=float, default=6.0, help='s to wait for a point to be passed')
    parser.add_argument('--probe-priority', type=int, default=0,
                        help='SCHED_FIFO priority for every thread of this probe once the nodes run (its DDS '
                             'receive threads included), so that its reception times measure the stream, not '
                             'its own scheduling on a loaded machine; 0 = the normal scheduler')
    parser.add_argument('--policy-param', action='append', default=[], metavar='NAME:=VALUE',
                        help='extra policy_node parameter (repeatable), e.g. referring_dwell:=8')
    parser.add_argument('--sim-param', action='append', default=[], metavar='NAME:=VALUE',
                        help='extra sim_bridge_node parameter (repeatable), e.g. joint_state_hz:=100')
    parser.add_argument('--tcp-hz', type=float, default=50.0,
                        help="rate at which the probe samples the executed tcp (sim_bridge_node's end_pose_hz; "
                             'the closest approach is taken between samples); 0 = at the joint-state rate')
    parser.add_argument('--ik-param', action='append', default=[], metavar='NAME:=VALUE',
                        help='extra ik_node parameter (repeatable), e.g. spin_margin_s:=0.0')
    procedures.add_arguments(parser)


def _points(task_name: str, seed: int, count: int) -> list:
    from sim_bridge.referring_points import via_point, via_rng
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    world = SimWorld(load_task(task_name))
    try:
        world.reset(seed)
        tcp, obj = world.tcp_pose()[:3].copy(), world.object_position().copy()
        out, j = [], 0
        while len(out) < count and j < 100 * count:
            p = np.asarray(via_point(world.task, via_rng(10_000 + j), tcp, obj), dtype=float)
            j += 1
            if not out or np.linalg.norm(p - out[-1]) > 0.06:
                out.append(p)
        return out
    finally:
        world.close()


class _Probe:
    """The bench's node: records targets, anchors, tcp and statuses with arrival times."""

    def __init__(self):
        from diagnostic_msgs.msg import DiagnosticStatus
        from geometry_msgs.msg import PointStamped, Pose, PoseStamped
        from nav_msgs.msg import Path as PathMsg
        from rclpy.node import Node
        from std_srvs.srv import Trigger
        from rev_msgs_py import qos, topics
        from rev_msgs_py.status import status_values
        self.node = Node('rev_bench_referring')
        self.targets, self.anchors, self.tcp = [], [], []
        self.ik = []  # (arrival time, rev/ik_status message, its status code)
        self.target_stamps = []  # header stamps of the targets (policy_node's clock at publishing)
        self.target_received = []  # when this process's middleware received them (system clock, s)
        self.policy, self.task = {}, {}
        self._values = status_values
        n = self.node
        n.create_subscription(PoseStamped, topics.TARGET_POSE, self._on_target, qos.COMMANDS)
        self.anchor_times = []  # (header stamp, middleware receipt), system clock s, per anchors message
        n.create_subscription(PathMsg, topics.ANCHORS, self._on_anchors, qos.LATCHED)
        n.create_subscription(Pose, topics.END_POSE, self._on_tcp, qos.STATE)
        n.create_subscription(DiagnosticStatus, topics.POLICY_STATUS, lambda m: self.policy.update(status_values(m)),
                              qos.LATCHED)
        n.create_subscription(DiagnosticStatus, topics.TASK_STATUS, lambda m: self.task.update(status_values(m)),
                              qos.LATCHED)
        n.create_subscription(DiagnosticStatus, topics.IK_STATUS, self._on_ik, qos.LATCHED)
        self.point_pub = n.create_publisher(PointStamped, topics.REFERRING_POINT, qos.COMMANDS)
        self.sim_reset = n.create_client(Trigger, topics.SIM_RESET)
        self.policy_reset = n.create_client(Trigger, topics.POLICY_RESET)

    def _on_target(self, m, info):
        p = m.pose.position
        self.targets.append((time.monotonic(), np.array([p.x, p.y, p.z])))
        self.target_stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
        received = info.get('received_timestamp') if isinstance(info, dict) else None
        self.target_received.append(1e-9 * received if received else np.nan)

    def _on_anchors(self, m, info):
        self.anchors.append((time.monotonic(), np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z]
                                                          for q in m.poses])))
        received = info.get('received_timestamp') if isinstance(info, dict) else None
        self.anchor_times.append((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec,
                                  1e-9 * received if received else np.nan))

    def _on_tcp(self, m):
        self.tcp.append((time.monotonic(), np.array([m.position.x, m.position.y, m.position.z])))

    def _on_ik(self, m):
        self.ik.append((time.monotonic(), m.message, self._values(m).get('status', '')))

    @property
    def ik_codes(self) -> list:
        """[(arrival time, rev/ik_status code)]."""
        return [(t, code) for t, _, code in self.ik]


def stale_stop_times(codes) -> list:
    """Arrival times at which rev/ik_status turned to stale_target_stopping: one per stale stop
    (the braking reports after it and the 'target stream stale' holding ones are not counted).

    Args:
        codes: [(arrival time s, status code)] in arrival order.
    """
    times, previous = [], ''
    for t, code in codes:
        if code == 'stale_target_stopping' and previous != code:
            times.append(t)
        previous = code
    return times


def stale_reports(ik_log) -> list:
    """ik_node's words on each stale stop once targets came again (how long none arrived, how
    old the first one back was: a stalled receiver or a paused stream), from its log."""
    try:
        lines = Path(ik_log).read_text(errors='replace').splitlines()
    except OSError:
        return []
    return [line.split(': ', 1)[-1] for line in lines if 'targets again after a stale stop' in line]


def _probe_threads_fifo(priority: int) -> str:
    """Put every thread of this process under SCHED_FIFO `priority` (the nodes, started
    before, keep their own scheduling); returns the scheduling in words."""
    if not priority:
        return 'normal'
    try:
        for tid in os.listdir('/proc/self/task'):
            os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(int(priority)))
    except (OSError, AttributeError) as err:
        return f'normal (SCHED_FIFO {priority} refused: {err})'
    return f'SCHED_FIFO {priority}'


def _measure_point(probe, point, t_pub, t_end, t_pub_wall=None, held=False) -> dict:
    """Figures of one point published at `t_pub` (monotonic s; `t_pub_wall` the system clock
    then): anchors_ms is split into anchors_stamped_ms (until policy_node stamped the message,
    its clock) and anchors_received_ms (until this process's middleware had it); the rest is
    this process's executor. `held`: the stream was stopped at the publish (the arm side's
    resync after a reset): resumed_ms says when it came back, and the gaps and stale stops are
    taken from then on."""
    hits = [n for n, (t, a) in enumerate(probe.anchors) if t_pub <= t <= t_end
            and np.min(np.linalg.norm(a - point, axis=1)) < 1e-3]
    anchors = [probe.anchors[n] for n in hits]
    out = {'point': point.tolist(), 'anchors_ms': None, 'first_target_ms': None,
           'anchors_stamped_ms': None, 'anchors_received_ms': None}
    if hits and t_pub_wall is not None and hits[0] < len(probe.anchor_times):
        stamped, received = probe.anchor_times[hits[0]]
        out['anchors_stamped_ms'] = 1000 * (stamped - t_pub_wall)
        out['anchors_received_ms'] = 1000 * (received - t_pub_wall) if np.isfinite(received) else None
    resumed = next((t for t, _ in probe.targets if t_pub <= t <= t_end), None) if held else None
    out['held_at_publish'], out['resumed_ms'] = bool(held), None if resumed is None else 1000 * (resumed - t_pub)
    start = t_pub - 0.5 if not held else (t_end if resumed is None else resumed)
    window = [n for n, (t, _) in enumerate(probe.targets) if start <= t <= t_end]
    targets = [probe.targets[n] for n in window]
    stamps = np.array([probe.target_stamps[n] for n in window])
    out['max_stamp_gap_ms'] = float(1000 * np.max(np.diff(stamps))) if len(stamps) > 1 else None
    received = np.array([probe.target_received[n] for n in window])
    out['max_received_gap_ms'] = (float(1000 * np.max(np.diff(received)))
                                  if len(received) > 1 and np.all(np.isfinite(received)) else None)
    if anchors:
        t_a, a = anchors[0]
        out['anchors_ms'] = 1000 * (t_a - t_pub)
        splice = next((n for n, (t, p) in enumerate(targets) if t >= t_pub and np.linalg.norm(p - a[0]) < 1e-9), None)
        if splice is not None and splice + 1 < len(targets) and targets[splice][0] >= t_a - 0.1:
            t_first = targets[splice + 1][0]
        else:
            t_first = next((t for t, _ in targets if t > t_a), None)
        out['first_target_ms'] = None if t_first is None else 1000 * (t_first - t_pub)
    times = np.array([t for t, _ in targets])
    out['max_gap_ms'] = float(1000 * np.max(np.diff(times))) if len(times) > 1 else None
    tcp = np.array([p for t, p in probe.tcp if t_pub <= t <= t_end])
    out['closest_cm'] = float(100 * closest_on_path(tcp, point)) if len(tcp) else None
    out['stale_stops'] = sum(1 for t in stale_stop_times(probe.ik_codes) if max(t_pub, start) <= t <= t_end)
    cmd = np.array([p for _, p in targets])
    out['commanded_closest_cm'] = float(100 * np.min(np.linalg.norm(cmd - point, axis=1))) if len(cmd) else None
    out['ik_statuses'] = sorted({text for t, text, _ in probe.ik if t_pub <= t <= t_end})
    out.update(_approach_timing(targets, [(t, p) for t, p in probe.tcp if t_pub <= t <= t_end], point, t_pub))
    return out


def closest_on_path(path, point) -> float:
    """Distance (m) from `point` (3,) to the polyline through the samples `path` (T, 3): the
    closest approach of a tcp sampled at a finite rate, taken between samples."""
    path, point = np.asarray(path, dtype=float).reshape(-1, 3), np.asarray(point, dtype=float)
    if len(path) == 1:
        return float(np.linalg.norm(path[0] - point))
    a, d = path[:-1], np.diff(path, axis=0)
    length2 = np.einsum('ij,ij->i', d, d)
    s = np.clip(np.einsum('ij,ij->i', point - a, d) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + s[:, None] * d - point, axis=1)))


def _approach_timing(targets, tcp, point, t_pub) -> dict:
    """When the anchor was commanded and when the arm came closest, to tell a late arm from a
    missed plan (s after the publish; distances cm; None where there is nothing to time).

    Args:
        targets: [(arrival s, (3,) position m)] of rev/target_pose in the point's window.
        tcp: [(arrival s, (3,) position m)] of end_pose in the window.
        point: (3,) the referring point, m.
    """
    out = {'anchor_streamed_s': None, 'anchor_held_s': None, 'lag_at_anchor_cm': None,
           'tcp_closest_s': None, 'tcp_speed_at_closest_mps': None}
    at = [t for t, p in targets if t >= t_pub and np.linalg.norm(p - point) < 1e-3]
    if len(tcp) < 2:
        return out
    times = np.array([t for t, _ in tcp])
    pos = np.array([p for _, p in tcp])
    dist = np.linalg.norm(pos - point, axis=1)
    n = int(np.argmin(dist))
    out['tcp_closest_s'] = float(times[n] - t_pub)
    a, b = max(n - 1, 0), min(n + 1, len(times) - 1)
    if times[b] > times[a]:
        out['tcp_speed_at_closest_mps'] = float(np.linalg.norm(pos[b] - pos[a]) / (times[b] - times[a]))
    if at:
        out['anchor_streamed_s'], out['anchor_held_s'] = float(at[0] - t_pub), float(at[-1] - at[0])
        out['lag_at_anchor_cm'] = float(100 * dist[min(int(np.searchsorted(times, at[0])), len(dist) - 1)])
    return out


def _print_row(count: int):
    def report(n: int, r: dict) -> None:
        held = f', held at the publish (resumed {r["resumed_ms"]} ms)' if r.get('held_at_publish') else ''
        print(f'[bench referring] {n + 1}/{count}: anchors {r["anchors_ms"]} ms, first target '
              f'{r["first_target_ms"]} ms, gap {r["max_gap_ms"]} ms, stale stops {r["stale_stops"]}, '
              f'closest {r["closest_cm"]} cm{held}', flush=True)
    return report


def _summary(rows, load) -> dict:
    def pct(key, q):
        vals = [r[key] for r in rows if r.get(key) is not None]
        return float(np.percentile(vals, q)) if vals else None
    closest = np.array([r['closest_cm'] for r in rows if r['closest_cm'] is not None])
    gaps = [r['max_gap_ms'] for r in rows if r['max_gap_ms'] is not None]
    received = [r['max_received_gap_ms'] for r in rows if r.get('max_received_gap_ms') is not None]
    return {
        'points': len(rows),
        'anchors_stamped_ms': {'median': pct('anchors_stamped_ms', 50), 'p95': pct('anchors_stamped_ms', 95)},
        'anchors_received_ms': {'median': pct('anchors_received_ms', 50), 'p95': pct('anchors_received_ms', 95)},
        'anchors_ms': {'median': pct('anchors_ms', 50), 'p95': pct('anchors_ms', 95), 'max': pct('anchors_ms', 100),
                       'missing': sum(r['anchors_ms'] is None for r in rows)},
        'first_target_ms': {'median': pct('first_target_ms', 50), 'p95': pct('first_target_ms', 95),
                            'max': pct('first_target_ms', 100)},
        'longest_target_gap_received_ms': max(received) if received else None,
        'target_received_gap_p95_of_point_maxima_ms': pct('max_received_gap_ms', 95),
        'longest_target_gap_arrival_ms': max(gaps) if gaps else None,
        'target_arrival_gap_p95_of_point_maxima_ms': pct('max_gap_ms', 95),
        'longest_target_gap_by_stamp_ms': max((r['max_stamp_gap_ms'] for r in rows if r['max_stamp_gap_ms']),
                                              default=None),
        'target_stamp_gap_p95_of_point_maxima_ms': pct('max_stamp_gap_ms', 95),
        'executed_within_5cm': float(np.mean(closest <= 5.0)) if len(closest) else None,
        'executed_within_1cm': float(np.mean(closest <= 1.0)) if len(closest) else None,
        'closest_cm_median': float(np.median(closest)) if len(closest) else None,
        'closest_cm_max': float(np.max(closest)) if len(closest) else None,
        'stale_target_stops': sum(r['stale_stops'] for r in rows),
        'reset_stale_stops': sum(r.get('reset_stale_stops', 0) for r in rows),
        'held_at_publish': sum(bool(r.get('held_at_publish')) for r in rows),
        'resumed_ms': {'median': pct('resumed_ms', 50), 'p95': pct('resumed_ms', 95), 'max': pct('resumed_ms', 100)},
        'dry_ticks': sum(r.get('dry_ticks', 0) for r in rows),
        'points_with_dry_ticks': sum(r.get('dry_ticks', 0) > 0 for r in rows), 'load_average': load,
    }


def run(args) -> int:
    """Run `rev bench referring`; prints the figures and writes them to args.out."""
    import rclpy
    from rev_runtime.executors import make_executor
    from rev_ros.bench._referring_procedures import _spin, run_points
    from rev_ros.demo.episode import NODES
    from rev_ros.demo.processes import NodeProcesses, ros_env
    from rev_ros.paths import checkpoint_path
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    points = _points(args.task, args.seed, args.points)
    sim_params = list(args.sim_param)
    if args.tcp_hz > 0 and not any(p.startswith('end_pose_hz:=') for p in sim_params):
        sim_params.insert(0, f'end_pose_hz:={args.tcp_hz}')
    ros_args = {'sim_bridge_node': ['-p', f'task:={args.task}', '-p', f'seed:={args.seed}',
                                    *[a for p in sim_params for a in ('-p', p)]],
                'ik_node': [a for p in args.ik_param for a in ('-p', p)],
                'policy_node': ['-p', f'checkpoint:={checkpoint_path(args.task)}', '-p', 'auto_start:=false',
                                *[a for p in args.policy_param for a in ('-p', p)]]}
    load = {'before': list(os.getloadavg())}
    rclpy.init()
    probe = _Probe()
    executor = make_executor()
    executor.add_node(probe.node)
    rows, probe_scheduling = [], 'normal'
    try:
        with NodeProcesses(out.parent / 'referring_logs', ros_env()) as procs:
            for name, module in NODES:
                procs.start(name, module, ros_args[name])
            if not _spin(executor, until=lambda: bool(probe.policy) and bool(probe.task) and len(probe.tcp) > 0,
                         timeout=120.0):
                procs.check_alive()
                raise TimeoutError('the nodes did not come up in 120 s')
            probe_scheduling = _probe_threads_fifo(args.probe_priority)
            rows = run_points(executor, probe, procs, points, args,
                              lambda *a: _measure_point(probe, *a), _print_row(len(points)))
            codes = procs.stop()
    finally:
        executor.shutdown()
        probe.node.destroy_node()
        rclpy.try_shutdown()
    load['after'] = list(os.getloadavg())
    summary = _summary(rows, load)
    summary['exit_codes'] = codes
    summary['policy_params'] = list(args.policy_param)
    summary['sim_params'] = sim_params
    summary['tcp_hz'] = args.tcp_hz
    summary['ik_stale_reports'] = stale_reports(out.parent / 'referring_logs' / 'ik_node.log')
    summary['ik_params'] = list(args.ik_param)
    summary['probe_scheduling'] = probe_scheduling
    summary['procedure'] = args.procedure
    if args.procedure == 'reset':
        summary['reset_wait_s'] = sorted(args.reset_wait)
    out.write_text(json.dumps({'summary': summary, 'points': rows}, indent=2))
    print(json.dumps(summary, indent=2))
    print(f'[bench referring] wrote {out}')
    return 0
