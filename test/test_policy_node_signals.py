"""policy_node stopped by SIGINT / SIGTERM in the middle of an episode (issue 11, item 4): exit code
0 and no traceback or abort ('terminate called ...') in 10 of 10 stops, 5 per signal.

The sim bridge and the IK node keep running across rounds; each round starts a fresh
policy_node, starts an episode with a referring point (the node waits in `ready` until then),
lets it plan and stream for half a second and signals it.
"""
import os
import signal
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from rev_ros.bench._fault_rig import PROBLEM_MARKERS  # noqa: E402
from rev_ros.demo.episode import sample_via_point  # noqa: E402
from rev_ros.demo.observer import DemoObserver  # noqa: E402
from rev_ros.demo.processes import NodeProcesses, ros_env  # noqa: E402
from rev_ros.paths import checkpoint_path  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ROUNDS_PER_SIGNAL = 5


def spin_until(executor, condition, timeout_s, what):
    end = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < end, f'timed out waiting for {what}'
        executor.spin_once(timeout_sec=0.05)


def test_policy_node_stops_cleanly_mid_episode(tmp_path):
    ns = f'policy_sig_{os.getpid()}'
    point = sample_via_point('pick_place', 1000)[0]
    rclpy.init()
    executor = SingleThreadedExecutor()
    observer = DemoObserver(namespace=ns)
    executor.add_node(observer)
    failures = []
    try:
        with NodeProcesses(tmp_path / 'arm', ros_env()) as arm:
            arm.start('sim_bridge_node', 'sim_bridge.node', ['-r', f'__ns:=/{ns}', '-p', 'seed:=1000'])
            arm.start('ik_node', 'rev_ros.nodes.ik_node', ['-r', f'__ns:=/{ns}'])
            for round_index in range(2 * ROUNDS_PER_SIGNAL):
                sig = signal.SIGINT if round_index % 2 == 0 else signal.SIGTERM
                log_path = tmp_path / f'policy_{round_index}.log'
                with open(log_path, 'w') as log:
                    proc = subprocess.Popen(
                        [sys.executable, '-m', 'rev_ros.nodes.policy_node', '--ros-args', '-r', f'__ns:=/{ns}',
                         '-p', f'checkpoint:={checkpoint_path("pick_place")}'],
                        stdout=log, stderr=subprocess.STDOUT, env=ros_env())
                observer.policy_status = {}
                spin_until(executor, lambda: observer.policy_status.get('state') == 'ready', 120, 'ready')
                observer.publish_point(point)
                spin_until(executor, lambda: observer.policy_status.get('state') == 'running', 30, 'running')
                end = time.monotonic() + 0.5
                while time.monotonic() < end:
                    executor.spin_once(timeout_sec=0.02)
                proc.send_signal(sig)
                try:
                    code = proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    code = 'hung'
                text = log_path.read_text(errors='replace')
                bad = [line for line in text.splitlines() if any(m in line for m in PROBLEM_MARKERS)]
                if code != 0 or bad:
                    failures.append((round_index, sig.name, code, bad[:3]))
                arm.check_alive()
    finally:
        executor.shutdown()
        observer.destroy_node()
        rclpy.try_shutdown()
    assert failures == []
