"""image_click_to_point over DDS on the sim bridge's real depth stream (the default 128 px 32FC1
one, and a RealSense-like 640 x 480 16UC1 mm one): a click (as rqt_image_view publishes it) on the
cube's pixel gives a referring point on the cube's top surface; a click without valid depth gives
no point. Plus the deprojection against sim_bridge's camera."""
import subprocess
import sys
import time

import numpy as np
import pytest

from rev_ros.nodes.image_click_to_point import deproject, sim_camera_pose, window_depth

CUBE_HALF_M = 0.02  # config/tasks/pick_place.yaml: object_size_m 0.04


def _sim_camera(width=128, height=128):
    import dataclasses

    from sim_bridge.camera import Camera
    from sim_bridge.sim_config import load_sim_config
    return Camera(dataclasses.replace(load_sim_config().camera, width=width, height=height))


def test_deprojection_matches_the_sim_camera():
    cam = _sim_camera()
    np.testing.assert_allclose(sim_camera_pose(), cam.base_T_camera, atol=1e-12)
    for u, v, d in [(10.0, 20.0, 0.8), (64.0, 64.0, 1.0), (120.0, 3.0, 0.6)]:
        np.testing.assert_allclose(deproject(u, v, d, cam.k, cam.base_T_camera), cam.deproject(u, v, d), atol=1e-12)


def test_window_depth_ignores_holes():
    depth = np.full((5, 5), np.nan)
    depth[2, 3] = 0.7
    assert window_depth(depth, 2, 2, 1, 5.0) == 0.7
    assert window_depth(depth, 0, 0, 1, 5.0) is None


REALSENSE_LIKE = ['-p', 'camera_width:=640', '-p', 'camera_height:=480', '-p', 'depth_encoding:=16UC1',
                  '-p', 'camera_hz:=5.0', '-p', 'render_process:=true']


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize('size, sim_args', [((128, 128), []), ((640, 480), REALSENSE_LIKE)], ids=['sim', 'realsense'])
def test_click_on_the_cube_gives_its_top_surface(size, sim_args):
    rclpy = pytest.importorskip('rclpy')
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import Point, PointStamped

    from helpers.processes import stop_processes
    from rev_msgs_py import qos, topics
    from rev_msgs_py.status import status_values
    procs = [subprocess.Popen([sys.executable, '-m', 'sim_bridge.node', '--ros-args', '-p', 'task:=pick_place',
                               '-p', 'seed:=1000', *sim_args],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True),
             subprocess.Popen([sys.executable, '-m', 'rev_ros.nodes.image_click_to_point'],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)]
    rclpy.init()
    node = rclpy.create_node('click_test')
    got, status = [], {}
    node.create_subscription(PointStamped, topics.REFERRING_POINT, got.append, qos.COMMANDS)
    node.create_subscription(DiagnosticStatus, topics.TASK_STATUS, lambda m: status.update(status_values(m)),
                             qos.LATCHED)
    click = node.create_publisher(Point, f'{topics.COLOR_IMAGE}_mouse_left', qos.COMMANDS)

    def spin_until(cond, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            rclpy.spin_once(node, timeout_sec=0.05)
        return cond()
    try:
        assert spin_until(lambda: 'object_position' in status, 90.0), 'no task status from the sim bridge'
        spin_until(lambda: False, 1.0)  # the cube settles, the click node gets depth + camera_info
        cube = np.array([float(v) for v in status['object_position'].split()])
        top = cube + [0.0, 0.0, CUBE_HALF_M]
        u, v, _ = _sim_camera(*size).project(top)
        for _ in range(40):  # until the click node has depth and camera_info
            click.publish(Point(x=float(round(u)), y=float(round(v)), z=0.0))
            if spin_until(lambda: bool(got), 0.5):
                break
        assert got, 'no referring point for a click on the cube'
        msg = got[-1]
        p = np.array([msg.point.x, msg.point.y, msg.point.z])
        assert msg.header.frame_id == 'base_link'
        assert abs(p[2] - top[2]) < 0.01, f'{p} is {abs(p[2] - top[2]) * 100:.1f} cm off the top surface'
        assert np.linalg.norm(p[:2] - top[:2]) < CUBE_HALF_M, f'{p} is not on the cube (top centre {top})'
        count = len(got)
        click.publish(Point(x=size[0] + 500.0, y=-3.0, z=0.0))  # outside the image: a warning, no point
        spin_until(lambda: False, 1.0)
        assert len(got) == count
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop_processes(*procs)


def test_every_parameter_is_described():
    import dataclasses
    from rev_msgs_py.params import field_descriptions
    from rev_ros.nodes.image_click_to_point import ImageClickConfig
    described = field_descriptions(ImageClickConfig)
    assert [f.name for f in dataclasses.fields(ImageClickConfig) if not described.get(f.name)] == []
