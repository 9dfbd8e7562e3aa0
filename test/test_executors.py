"""rev_runtime.executors: the executor choice and ThreadWake under both executor kinds."""
import threading
import time

import pytest

from rev_runtime import executors


def test_kind_from_the_environment(monkeypatch):
    monkeypatch.delenv(executors.EXECUTOR_ENV, raising=False)
    assert executors.executor_kind() == 'single'
    monkeypatch.setenv(executors.EXECUTOR_ENV, ' Events ')
    assert executors.executor_kind() == 'events'  # Jazzy's rclpy >= 7.1.4 has it
    monkeypatch.setenv(executors.EXECUTOR_ENV, 'multi')
    with pytest.raises(ValueError, match='REV_EXECUTOR'):
        executors.executor_kind()


@pytest.mark.parametrize('kind', executors.EXECUTOR_KINDS)
def test_thread_wake_runs_the_callback_on_the_spinning_thread(monkeypatch, kind):
    import rclpy
    from rclpy.context import Context
    monkeypatch.setenv(executors.EXECUTOR_ENV, kind)
    context = Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node(f'wake_{kind}', context=context)
        calls = []
        wake = executors.ThreadWake(node, lambda: calls.append((time.monotonic(), threading.get_ident())))
        executor = executors.make_executor(context)
        assert type(executor).__name__ == {'events': 'EventsExecutor', 'single': 'SingleThreadedExecutor'}[kind]
        executor.add_node(node)
        sent = []

        def worker():
            for _ in range(5):
                time.sleep(0.05)
                sent.append(time.monotonic())
                wake.trigger()
        thread = threading.Thread(target=worker)
        thread.start()
        end = time.monotonic() + 3.0
        while time.monotonic() < end and len(calls) < 5:
            executor.spin_once(timeout_sec=0.1)
        thread.join()
        assert len(calls) == 5, f'{len(calls)} of 5 wake-ups arrived'
        assert {ident for _, ident in calls} == {threading.get_ident()}
        assert all(0.0 <= c - s < 0.5 for (c, _), s in zip(calls, sent))
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('module', ['rev_ros.nodes.ik_node', 'sim_bridge.node'])
def test_a_bad_rev_executor_is_a_one_line_start_up_failure(module):
    import os
    import subprocess
    import sys
    env = dict(os.environ, REV_EXECUTOR='threads')
    proc = subprocess.run([sys.executable, '-m', module], env=env, capture_output=True, text=True, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out
    assert 'start-up failed' in out and 'REV_EXECUTOR' in out and 'Traceback' not in out
