"""A node whose clean-up hangs still ends after SIGINT (stacks printed, exit 1); SIGUSR1 prints
the stacks of a running node, which goes on and then stops cleanly (rev_runtime.stop_watch).

Each case runs a real rclpy node through run_node in its own process and signals it from here.
"""
import signal
import subprocess
import sys
import time

import pytest

# a node whose destroy_node blocks (as a clean-up stuck on a lock would) when HANG is set
NODE_SCRIPT = """
import sys, threading
from rclpy.node import Node
from rev_ros.nodes.runner import run_node

class Stuck(Node):
    def __init__(self):
        super().__init__('stuck_cleanup')
        self.create_timer(0.05, lambda: None)
        print('READY', flush=True)

    def destroy_node(self):
        if HANG:
            threading.Event().wait()  # the clean-up that never returns
        return super().destroy_node()

HANG = sys.argv[1] == 'hang'
sys.exit(run_node('stuck', 'test node', object, Stuck, args=[], stop_deadline_s=float(sys.argv[2])))
"""


def _start(mode: str, deadline_s: float) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, '-u', '-c', NODE_SCRIPT, mode, str(deadline_s)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout.readline().strip() == 'READY', proc.stdout.read()
    return proc


def _stop(proc, sig, timeout_s: float = 30.0):
    proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail('the process did not end: ' + proc.communicate()[0][-2000:])
    return proc.returncode, out


def test_a_hung_cleanup_prints_the_stacks_and_exits_1_after_the_deadline():
    proc = _start('hang', deadline_s=2.0)
    t0 = time.monotonic()
    code, out = _stop(proc, signal.SIGINT)
    assert code == 1, out
    assert 1.5 <= time.monotonic() - t0 < 20.0
    assert 'Timeout (0:00:02)!' in out
    assert 'in destroy_node' in out  # the stack says where it hung


def test_sigusr1_prints_the_stacks_and_the_node_goes_on_then_stops_cleanly():
    proc = _start('clean', deadline_s=2.0)
    proc.send_signal(signal.SIGUSR1)
    time.sleep(1.0)
    assert proc.poll() is None, 'SIGUSR1 must not stop the node'
    code, out = _stop(proc, signal.SIGTERM)
    assert code == 0, out
    assert 'most recent call first' in out and 'Timeout' not in out
