"""Executor overhead: CPU a node spends per received message, EventsExecutor vs SingleThreadedExecutor,
and a subscription the executor never wakes for ('polled': rev_runtime.polled, taken by the timer).

A publisher process sends sensor_msgs/JointState (7 joints) at `--rate` Hz, as the PiPER driver
and sim_bridge_node do; for each executor kind a fresh subscriber process (one subscription
with an empty callback and a 30 Hz timer, spun the way the project's nodes spin:
`spin_once(timeout_sec=0.1)` until stopped) runs `--seconds` after a 2 s warm-up, and reports
the messages it took and its own CPU time (user + system) over that window; 'polled' spins a
SingleThreadedExecutor and its 30 Hz timer takes every message waiting (depth 10). The figure per kind:
CPU percent of one core and CPU microseconds per message. REV_EXECUTOR (rev_runtime.executors)
selects the kind in the nodes.
"""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from rev_runtime.executors import EXECUTOR_KINDS

KINDS = EXECUTOR_KINDS + ('polled',)
TOPIC = '/rev_bench_executor/joint_states'


def add_arguments(parser) -> None:
    """Options of `rev bench executor`."""
    parser.add_argument('--rate', type=float, default=200.0, help='published messages per second')
    parser.add_argument('--seconds', type=float, default=8.0, help='measured seconds per executor kind')
    parser.add_argument('--kinds', nargs='+', default=list(KINDS), choices=KINDS)


def _publish(rate: float, seconds: float) -> None:
    import rclpy
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('rev_bench_executor_pub')
    pub = node.create_publisher(JointState, TOPIC, 10)
    msg = JointState(name=[f'joint{i}' for i in range(1, 8)], position=[0.0] * 7, velocity=[0.0] * 7)
    period, deadline, end = 1.0 / rate, time.monotonic(), time.monotonic() + seconds
    while time.monotonic() < end:
        pub.publish(msg)
        deadline += period
        time.sleep(max(deadline - time.monotonic(), 0.0))
    node.destroy_node()
    rclpy.try_shutdown()


def _subscribe(kind: str, seconds: float) -> None:
    import rclpy
    from sensor_msgs.msg import JointState
    from rev_runtime.executors import make_executor
    rclpy.init()
    node = rclpy.create_node('rev_bench_executor_sub')
    count = [0]
    if kind == 'polled':
        from rev_msgs_py import qos
        from rev_runtime.polled import PolledSubscription
        polled = PolledSubscription(node, JointState, TOPIC, qos.STATE)
        node.create_timer(1.0 / 30.0, lambda: count.__setitem__(0, count[0] + len(polled.take_all())))
    else:
        node.create_subscription(JointState, TOPIC, lambda _m: count.__setitem__(0, count[0] + 1), 10)
        node.create_timer(1.0 / 30.0, lambda: None)
    executor = make_executor(kind='single' if kind == 'polled' else kind)
    executor.add_node(node)

    def spin(duration):
        end = time.monotonic() + duration
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
    spin(2.0)
    n0, c0, t0 = count[0], os.times(), time.monotonic()
    spin(seconds)
    c1, wall = os.times(), time.monotonic() - t0
    cpu = (c1.user + c1.system) - (c0.user + c0.system)
    print(json.dumps({'kind': kind, 'messages': count[0] - n0, 'wall_s': wall, 'cpu_s': cpu}), flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()


def _measure(kind: str, args, env) -> dict:
    me = [sys.executable, '-m', 'rev_ros.bench.executor']
    pub = subprocess.Popen(me + ['publish', str(args.rate), str(args.seconds + 4.0)], env=env)
    try:
        out = subprocess.run(me + ['subscribe', kind, str(args.seconds)], env=env, capture_output=True, text=True,
                             timeout=args.seconds + 60, check=True).stdout
    finally:
        pub.wait(timeout=args.seconds + 30)
    row = json.loads(out.strip().splitlines()[-1])
    row['cpu_percent'] = 100.0 * row['cpu_s'] / row['wall_s']
    row['cpu_us_per_message'] = 1e6 * row['cpu_s'] / max(row['messages'], 1)
    return row


def run(args) -> int:
    """Run `rev bench executor`; prints the figures and writes them to args.out."""
    from rev_ros.demo.processes import ros_env
    env = ros_env()
    rows = []
    for kind in args.kinds:
        rows.append(_measure(kind, args, env))
        r = rows[-1]
        print(f'[bench executor] {kind}: {r["messages"]} messages in {r["wall_s"]:.1f} s, CPU {r["cpu_percent"]:.1f}% '
              f'of a core, {r["cpu_us_per_message"]:.0f} us per message', flush=True)
    result = {'rate_hz': args.rate, 'seconds': args.seconds, 'rows': rows, 'load_average': list(os.getloadavg()),
              'cpus': os.cpu_count()}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    print(f'[bench executor] wrote {out}')
    return 0


if __name__ == '__main__':
    role = sys.argv[1]
    if role == 'publish':
        _publish(float(sys.argv[2]), float(sys.argv[3]))
    elif role == 'subscribe':
        _subscribe(sys.argv[2], float(sys.argv[3]))
