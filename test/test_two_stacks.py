"""Two complete stacks (sim bridge, IK, policy) in namespaces /left and /right on one DDS domain
(issue 13): each follows its own referring point and neither sees the other's commands."""
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from rev_msgs_py import topics  # noqa: E402
from rev_ros.demo.episode import NODES, sample_via_point  # noqa: E402
from rev_ros.demo.observer import DemoObserver  # noqa: E402
from rev_ros.demo.processes import NodeProcesses, ros_env  # noqa: E402
from rev_ros.paths import checkpoint_path  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
STACKS = {'left': 1000, 'right': 1003}   # namespace -> scene seed


def spin_until(executor, condition, timeout_s, procs, what):
    end = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < end, f'timed out waiting for {what}'
        procs.check_alive()
        executor.spin_once(timeout_sec=0.05)


def test_two_namespaced_stacks_follow_their_own_points(tmp_path):
    checkpoint = checkpoint_path('pick_place')
    points = {ns: sample_via_point('pick_place', seed)[0] for ns, seed in STACKS.items()}
    assert np.linalg.norm(points['left'] - points['right']) > 0.03, 'pick seeds with distinct points'
    rclpy.init()
    executor = SingleThreadedExecutor()
    observers = {ns: DemoObserver(namespace=ns) for ns in STACKS}
    for obs in observers.values():
        executor.add_node(obs)
    try:
        with NodeProcesses(tmp_path / 'logs', ros_env()) as procs:
            for ns, seed in STACKS.items():
                extra = {'sim_bridge_node': ['-p', 'task:=pick_place', '-p', f'seed:={seed}'], 'ik_node': [],
                         'policy_node': ['-p', f'checkpoint:={checkpoint}', '-p', 'auto_start:=false']}
                for name, module in NODES:
                    procs.start(f'{ns}_{name}', module, ['-r', f'__ns:=/{ns}', *extra[name]])
            spin_until(executor, lambda: all(o.inputs_ready() for o in observers.values()), 120, procs, 'inputs')
            for obs in observers.values():
                obs.call(obs.sim_reset, executor)
            for obs in observers.values():
                obs.recording = True
                obs.call(obs.policy_reset, executor)
            for ns, obs in observers.items():
                obs.publish_point(points[ns])
            spin_until(executor, lambda: all(o.policy_status.get('state') == 'done' for o in observers.values()),
                       120, procs, 'both episodes')
            node = observers['left']
            publishers = {name: node.count_publishers(name) for name in (
                f'/left/{topics.JOINT_CTRL_SINGLE}', f'/right/{topics.JOINT_CTRL_SINGLE}',
                f'/{topics.JOINT_CTRL_SINGLE}',
                f'/left/{topics.TARGET_POSE}', f'/right/{topics.TARGET_POSE}', f'/{topics.TARGET_POSE}')}
            codes = procs.stop()
    finally:
        executor.shutdown()
        for obs in observers.values():
            obs.destroy_node()
        rclpy.try_shutdown()
    assert publishers == {f'/left/{topics.JOINT_CTRL_SINGLE}': 1, f'/right/{topics.JOINT_CTRL_SINGLE}': 1,
                          f'/{topics.JOINT_CTRL_SINGLE}': 0, f'/left/{topics.TARGET_POSE}': 1,
                          f'/right/{topics.TARGET_POSE}': 1, f'/{topics.TARGET_POSE}': 0}
    for ns, obs in observers.items():
        path = obs.tcp_path()
        own = np.min(np.linalg.norm(path - points[ns], axis=1))
        assert own <= 0.05, f'{ns} missed its own point by {own:.3f} m'
        anchors = obs.anchors
        assert np.min(np.linalg.norm(anchors - points[ns], axis=1)) < 1e-3, f'{ns} plan is not through its point'
    assert all(code == 0 for code in codes.values()), codes
