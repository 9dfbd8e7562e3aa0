"""Spin a few rclpy nodes until a condition holds."""
import time

from rclpy.executors import SingleThreadedExecutor


def spin_nodes_until(nodes, cond, limit_s=10.0) -> bool:
    """Spin `nodes` on one executor until `cond()` is true or `limit_s` passes; returns cond()."""
    executor = SingleThreadedExecutor()
    for n in nodes:
        executor.add_node(n)
    end = time.monotonic() + limit_s
    while time.monotonic() < end and not cond():
        executor.spin_once(timeout_sec=0.05)
    for n in nodes:
        executor.remove_node(n)
    return cond()

