"""robot_state: link transforms agree with the kinematics, the URDF is latched over DDS."""
import os
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from builtin_interfaces.msg import Time  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from helpers.processes import assert_help_runs, stop_processes  # noqa: E402
from rev_msgs_py import qos  # noqa: E402
from rev_ros.arm.kinematics import PiperKinematics  # noqa: E402
from rev_ros.nodes.robot_state import link_transforms  # noqa: E402


def test_tcp_transform_matches_forward_kinematics():
    kin = PiperKinematics()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(kin.lower, kin.upper)
        by_child = {t.child_frame_id: t for t in link_transforms(kin, q, 'base_link', Time())}
        assert {'link1', 'link6', 'tcp'} <= set(by_child)
        tr = by_child['tcp'].transform.translation
        assert np.allclose([tr.x, tr.y, tr.z], kin.fk(q).position, atol=1e-9)
        r = by_child['tcp'].transform.rotation
        assert abs(abs(np.dot([r.x, r.y, r.z, r.w], kin.fk(q).quaternion_xyzw)) - 1.0) < 1e-9


def test_help():
    assert_help_runs('rev_ros.nodes.robot_state', 'robot_state', ['robot_description', 'camera_pose'])


@pytest.mark.ros
def test_description_is_latched_and_namespaced():
    ns = f'/rs_{os.getpid()}'
    proc = subprocess.Popen([sys.executable, '-m', 'rev_ros.nodes.robot_state', '--ros-args', '-r', f'__ns:={ns}'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('rs_client', context=context)
    got = []
    try:
        time.sleep(1.0)   # subscribe late: the description must still arrive (latched)
        node.create_subscription(String, f'{ns}/robot_description', got.append, qos.LATCHED)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        end = time.monotonic() + 60
        while not got and time.monotonic() < end and proc.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        assert got and '<robot' in got[0].data
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        stop_processes(proc)
    log = proc.stdout.read()
    assert 'Traceback' not in log and proc.returncode == 0, log
