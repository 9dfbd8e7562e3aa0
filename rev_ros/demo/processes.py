"""Start node processes and shut them all down cleanly (SIGINT, then SIGTERM, then SIGKILL)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def ros_env(extra=None) -> dict:
    """The environment for child nodes: DDS on loopback unless the user chose otherwise."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('PYTHONUNBUFFERED', '1')
    env.update(extra or {})
    return env


class NodeProcesses:
    """A group of node subprocesses, each logging to `<log_dir>/<name>.log`.

    Args:
        log_dir: directory for the per-node logs.
        env: environment of the children (see ros_env).
    """

    def __init__(self, log_dir, env=None):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = env or ros_env()
        self.procs = {}

    def start(self, name: str, module: str, ros_args=()) -> subprocess.Popen:
        """Run `python -m <module> --ros-args ...` as node `name`."""
        log = open(self.log_dir / f'{name}.log', 'w')
        cmd = [sys.executable, '-m', module]
        if ros_args:
            cmd += ['--ros-args', *ros_args]
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env,
                                start_new_session=True)
        self.procs[name] = (proc, log)
        return proc

    def check_alive(self):
        """Raise RuntimeError naming the first node that exited, with the tail of its log."""
        for name, (proc, _log) in self.procs.items():
            if proc.poll() is not None:
                tail = (self.log_dir / f'{name}.log').read_text()[-2000:]
                raise RuntimeError(f'{name} exited with code {proc.returncode}; log tail:\n{tail}')

    def stop(self, timeout_s: float = 5.0) -> dict:
        """Stop every node: SIGINT, wait, SIGTERM, wait, SIGKILL. Returns {name: exit code}.

        The wait after SIGINT outlasts the nodes' own stop deadline (rev_runtime.stop_watch), so
        that a node whose clean-up hangs prints every thread's stack into its log and exits 1
        before it is killed; a clean stop takes well under a second, so nothing waits longer."""
        from rev_runtime.stop_watch import STOP_DEADLINE_S
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [p for p, _ in self.procs.values() if p.poll() is None]
            if not alive:
                break
            for p in alive:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
            wait_s = max(timeout_s, STOP_DEADLINE_S + 2.0) if sig == signal.SIGINT else timeout_s
            deadline = time.monotonic() + wait_s
            while time.monotonic() < deadline and any(p.poll() is None for p in alive):
                time.sleep(0.05)
        codes = {}
        for name, (proc, log) in self.procs.items():
            codes[name] = proc.poll()
            log.close()
        return codes

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
        return False
