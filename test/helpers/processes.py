"""Shared subprocess handling for the node tests."""
import os
import subprocess
import sys
from pathlib import Path


def stop_processes(*procs, timeout_s: float = 10.0) -> None:
    """Terminate every process, wait for it, and kill it if it does not exit in time."""
    for proc in procs:
        proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def assert_help_runs(module: str, executable: str, needles) -> None:
    """`python -m module --help` and the console script `-h` exit 0 without touching ROS.

    An invalid ROS_DOMAIN_ID makes rclpy.init fail, so a node that initialised ROS would fail.
    Every string of `needles` must appear in the printed usage.
    """
    env = dict(os.environ, ROS_DOMAIN_ID='250')
    for cmd in ([sys.executable, '-m', module, '--help'], [str(Path(sys.executable).parent / executable), '-h']):
        if not Path(cmd[0]).exists():
            continue
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env)
        assert out.returncode == 0, out.stderr
        for needle in needles:
            assert needle in out.stdout, needle
