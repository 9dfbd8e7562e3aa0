"""A node whose rclpy destroy_node never returns (seen once in CI) still exits 0, within
DESTROY_TIMEOUT_S, saying so, after its on_exit ran; a normal one goes on to rclpy's shutdown."""
import subprocess
import sys
import time

from rev_ros.nodes.runner import DESTROY_TIMEOUT_S

CODE = '''
import threading, types
from rev_ros.nodes import runner
hang = {hang}
node = types.SimpleNamespace(destroy_node=(threading.Event().wait if hang else (lambda: print("destroyed"))))
runner._shutdown_quietly("demo", node, lambda _n: print("on_exit ran", flush=True))
print("returned", flush=True)
'''


def _run(hang: bool):
    start = time.monotonic()
    out = subprocess.run([sys.executable, '-c', CODE.format(hang=hang)], capture_output=True, text=True,
                         timeout=60)
    return out, time.monotonic() - start


def test_a_destroy_node_that_never_returns_ends_the_process_cleanly():
    out, seconds = _run(hang=True)
    assert out.returncode == 0, out.stderr
    assert 'on_exit ran' in out.stdout
    assert f'destroy_node during shutdown: not finished after {DESTROY_TIMEOUT_S:.0f} s; exiting' in out.stdout
    assert 'returned' not in out.stdout
    assert DESTROY_TIMEOUT_S <= seconds < DESTROY_TIMEOUT_S + 10.0


def test_a_normal_destroy_node_goes_on_to_the_shutdown():
    out, _ = _run(hang=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ['on_exit', 'ran', 'destroyed', 'returned']
