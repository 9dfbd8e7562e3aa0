"""policy_node over real DDS: streaming, bad referring points, stale camera, bad checkpoints.

The test process plays the robot: it publishes /joint_states and camera frames rendered by the
real simulator, and listens to /rev/target_pose and /rev/policy_status.
"""
import subprocess
import sys
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PointStamped, PoseStamped  # noqa: E402
from sensor_msgs.msg import Image, JointState  # noqa: E402

from helpers.processes import stop_processes  # noqa: E402
from rev_msgs_py import qos, topics  # noqa: E402
from rev_msgs_py.geometry import make_point_stamped  # noqa: E402
from rev_msgs_py.image import numpy_to_image  # noqa: E402
from rev_msgs_py.joint_state import build_joint_state  # noqa: E402
from rev_msgs_py.status import status_values  # noqa: E402
from rev_ros.arm import robot  # noqa: E402
from rev_ros.paths import checkpoint_path  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CHECKPOINT = checkpoint_path('pick_place')


def _scene_image():
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    world = SimWorld(load_task('pick_place'))
    world.reset(1000)
    rgb, _ = world.render()
    world.close()
    return rgb


class FakeRobot:
    """Publishes joint states and camera frames; records targets and statuses."""

    def __init__(self):
        self.node = rclpy.create_node('policy_node_test')
        self.rgb = _scene_image()
        self.images_on = True
        self.targets = []
        self.statuses = []
        self.js_pub = self.node.create_publisher(JointState, topics.JOINT_STATES, qos.STATE)
        self.img_pub = self.node.create_publisher(Image, topics.COLOR_IMAGE, qos.SENSOR_DATA)
        self.point_pub = self.node.create_publisher(PointStamped, topics.REFERRING_POINT, qos.COMMANDS)
        self.node.create_subscription(PoseStamped, topics.TARGET_POSE, self._on_target, qos.COMMANDS)
        self.node.create_subscription(DiagnosticStatus, topics.POLICY_STATUS, self._on_status, qos.LATCHED)
        self.node.create_timer(1 / 50, self._publish_joints)
        self.node.create_timer(1 / 30, self._publish_image)

    def _publish_joints(self):
        names = list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT]
        self.js_pub.publish(build_joint_state(names, list(robot.HOME_Q) + [0.08]))

    def _publish_image(self):
        if self.images_on:
            self.img_pub.publish(numpy_to_image(self.rgb, 'rgb8', 'camera_color_optical_frame'))

    def _on_target(self, msg):
        self.targets.append((time.monotonic(), msg))

    def _on_status(self, msg):
        self.statuses.append((time.monotonic(), msg.message, status_values(msg)))

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.02)

    def spin_until(self, condition, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.02)
        return False

    def status_after(self, t0, needle):
        """The status message or its `warnings` value (every warning of the last 5 s) said
        `needle` after t0: the message shows only the newest warning, and the status topic keeps
        one sample, so a warning followed within milliseconds by another may never be the
        message a subscriber takes (the killed-planner test of test_policy_node_recovery.py failed so)."""
        return any(t >= t0 and (needle in message or needle in str(v.get('warnings', '')))
                   for t, message, v in self.statuses)

    def targets_since(self, t0):
        return sum(1 for t, _ in self.targets if t >= t0)


@pytest.fixture(scope='module')
def policy_process():
    if not (CHECKPOINT / 'config.json').is_file():
        pytest.fail(f'bundled checkpoint missing at {CHECKPOINT}')
    proc = subprocess.Popen([sys.executable, '-m', 'rev_ros.nodes.policy_node', '--ros-args',
                             '-p', f'checkpoint:={CHECKPOINT}', '-p', 'camera_timeout_s:=0.5',
                             '-p', 'auto_start:=true'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    fake = FakeRobot()
    yield proc, fake
    fake.node.destroy_node()
    rclpy.try_shutdown()
    stop_processes(proc)


def test_streams_targets_and_rejects_bad_input(policy_process):
    proc, fake = policy_process
    assert fake.spin_until(lambda: len(fake.targets) >= 5, 60.0), 'policy_node streamed no targets'
    bad = [
        (make_point_stamped([float('nan'), 0.0, 0.2]), 'must be finite'),
        (make_point_stamped([0.3, 0.0, 0.2], frame_id='camera_link'), 'unknown'),
        (make_point_stamped([0.3, 0.0, 0.2], frame_id=''), 'frame_id'),
        (make_point_stamped([2.0, 0.0, 2.0]), 'outside workspace'),
    ]
    for msg, needle in bad:
        t0 = time.monotonic()
        fake.point_pub.publish(msg)
        assert fake.spin_until(lambda: fake.status_after(t0, needle), 10.0), f'no status containing {needle!r}'
        assert proc.poll() is None, 'policy_node died on bad input'
    t0 = time.monotonic()
    fake.spin_for(1.0)
    assert fake.targets_since(t0) >= 10, 'streaming stopped after rejected points'
    assert all(np.isfinite(m.pose.position.x) for _, m in fake.targets)


def test_valid_point_is_accepted_with_slot(policy_process):
    _proc, fake = policy_process
    t0 = time.monotonic()
    fake.point_pub.publish(make_point_stamped([0.25, 0.05, 0.15]))

    def has_k():
        return any(t >= t0 and v.get('k', '') not in ('', None) and v.get('referring_point')
                   for t, _, v in fake.statuses)
    assert fake.spin_until(has_k, 15.0), 'accepted point never produced a temporal slot k'


def test_stale_camera_holds_and_resumes(policy_process):
    _proc, fake = policy_process
    t0 = time.monotonic()
    fake.point_pub.publish(make_point_stamped([0.22, -0.05, 0.18]))  # restart so the episode is long enough
    fake.spin_for(0.5)
    fake.images_on = False
    t_off = time.monotonic()
    assert fake.spin_until(lambda: fake.status_after(t_off, 'no camera image'), 5.0)
    fake.spin_for(0.3)
    held = time.monotonic()
    fake.spin_for(1.0)
    assert fake.targets_since(held) == 0, 'targets kept streaming with a stale camera'
    fake.images_on = True
    resumed = time.monotonic()
    assert fake.spin_until(lambda: fake.targets_since(resumed) >= 5, 10.0), 'streaming did not resume'
    assert t0 < resumed


@pytest.mark.parametrize('make_bad', ['missing', 'corrupt'])
def test_bad_checkpoint_fails_at_startup_naming_the_file(tmp_path, make_bad):
    ckpt = tmp_path / 'ckpt'
    if make_bad == 'corrupt':
        ckpt.mkdir()
        (ckpt / 'config.json').write_text('{not json')
    out = subprocess.run([sys.executable, '-m', 'rev_ros.nodes.policy_node', '--ros-args',
                          '-p', f'checkpoint:={ckpt}'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 1, out.stdout + out.stderr
    assert str(ckpt) in out.stdout + out.stderr
