"""A user driving policy_node over DDS, for test_policy_node_ready.py, _referring.py and _recovery.py.

`User` is the test's robot (joint states, rendered camera frames, an ik_node status publisher)
plus what a user touches (anchors, markers, a path, rev/reset, rev/clear_point, parameters).
`policy_stack` starts policy_node with the shipped config/nodes/policy_node.yaml; `known_state`
brings a running node back to the state every test starts from, whatever the test before it did.
"""
import ast
import os
import subprocess
import sys
import time
from contextlib import contextmanager

import numpy as np
import yaml

import rclpy
from nav_msgs.msg import Path
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from diagnostic_msgs.msg import DiagnosticStatus
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from helpers.processes import stop_processes
from rev_msgs_py import qos, topics
from rev_msgs_py.geometry import pose7_to_pose_stamped
from rev_msgs_py.joint_state import build_joint_state
from rev_msgs_py.status import make_status
from rev_ros.arm import robot
from rev_ros.paths import checkpoint_path, config_path
from test_policy_node import FakeRobot

CHECKPOINT = checkpoint_path('pick_place')
PARAMS_FILE = config_path('nodes', 'policy_node.yaml')
STRING_LISTS = ('frame_aliases', 'extra_frames')  # list parameters of strings (the others: numbers)


class User(FakeRobot):
    """FakeRobot plus what a user touches: anchors, markers, a path, reset, parameters, and an
    ik_node side (a status publisher saying 'holding') that a test can take away."""

    def __init__(self):
        super().__init__()
        self.q = np.asarray(robot.HOME_Q, dtype=float)
        self.anchors = []
        self.markers = []
        self.changed = set()  # parameters a test changed (known_state puts them back)
        self.node.create_subscription(Path, topics.ANCHORS, lambda m: self.anchors.append((time.monotonic(), m)),
                                      qos.LATCHED)
        self.node.create_subscription(MarkerArray, topics.MARKERS, lambda m: self.markers.append(m), qos.LATCHED)
        self.path_pub = self.node.create_publisher(Path, 'referring_path', qos.COMMANDS)
        self.reset = self.node.create_client(Trigger, topics.POLICY_RESET)
        self.clear = self.node.create_client(Trigger, topics.POLICY_CLEAR_POINT)
        self.set_params = self.node.create_client(SetParameters, '/policy_node/set_parameters')
        self.ik_pub = None
        self.set_arm_side(True)

    def _publish_joints(self):
        names = list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT]
        self.js_pub.publish(build_joint_state(names, list(self.q) + [0.08]))

    def set_arm_side(self, present: bool):
        """ik_node's status publisher there (saying 'holding') or gone."""
        if present and self.ik_pub is None:
            self.ik_pub = self.node.create_publisher(DiagnosticStatus, topics.IK_STATUS, qos.LATCHED)
            self.say_ik('holding')
        elif not present and self.ik_pub is not None:
            self.node.destroy_publisher(self.ik_pub)
            self.ik_pub = None

    def say_ik(self, word: str):
        """Publish ik_node's status word (policy_node holds while it is 'resyncing')."""
        self.ik_pub.publish(make_status('ik_node', 'ok', word, {'status': word}))

    def call(self, client, request, timeout=20.0):
        assert client.wait_for_service(timeout_sec=timeout), f'{client.srv_name} not available'
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout), f'{client.srv_name} did not answer'
        return future.result()

    def set_param(self, name, value):
        if isinstance(value, str):
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        elif isinstance(value, bool):
            pv = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
        elif isinstance(value, float):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        elif isinstance(value, list) and (value and isinstance(value[0], str) or not value and name in STRING_LISTS):
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING_ARRAY, string_array_value=value)
        elif isinstance(value, list) and all(isinstance(v, int) for v in value):
            pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY, integer_array_value=value)
        elif isinstance(value, list):
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=[float(v) for v in value])
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=int(value))
        result = self.call(self.set_params, SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
        if result.results[0].successful:
            self.changed.add(name)
        return result.results[0]

    def restore_params(self):
        """Every parameter a test set back to its value in the params file."""
        shipped = yaml.safe_load(PARAMS_FILE.read_text())['policy_node']['ros__parameters']
        for name in sorted(self.changed):
            result = self.set_param(name, shipped[name])
            assert result.successful, f'{name} could not be put back to {shipped[name]!r}: {result.reason}'
        self.changed = set()

    def clear_records(self):
        for record in (self.targets, self.statuses, self.anchors, self.markers):
            record.clear()

    def last_status(self):
        return self.statuses[-1] if self.statuses else (0.0, '', {})

    def anchors_through(self, point, since, tol=1e-3):
        for t, msg in self.anchors:
            if t >= since:
                xyz = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses])
                if np.min(np.linalg.norm(xyz - point, axis=1)) < tol:
                    return True
        return False

    def publish_path(self, points, frame='base_link'):
        msg = Path()
        msg.header.frame_id = frame
        msg.poses = [pose7_to_pose_stamped(np.concatenate([p, [0, 0, 0, 1]]), frame) for p in points]
        self.path_pub.publish(msg)

    def target_positions(self, since):
        return np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                         for t, m in self.targets if t >= since])


@contextmanager
def policy_stack(log_dir, *params):
    """policy_node (the shipped parameters, the bundled checkpoint, `params` as `name:=value`) and a
    User, as (proc, user); the node's output goes to `log_dir`/policy_node.log (proc.log_path): an
    unread pipe fills up (64 KiB) and then blocks every write of the node."""
    if not (CHECKPOINT / 'config.json').is_file():
        raise AssertionError(f'bundled checkpoint missing at {CHECKPOINT}')
    log = open(log_dir / 'policy_node.log', 'w')
    args = [a for p in (f'checkpoint:={CHECKPOINT}', *params) for a in ('-p', p)]
    proc = subprocess.Popen([sys.executable, '-m', 'rev_ros.nodes.policy_node', '--ros-args',
                             '--params-file', str(PARAMS_FILE), *args], stdout=log, stderr=subprocess.STDOUT, text=True)
    proc.log_path = log.name
    rclpy.init()
    user = User()
    try:
        yield proc, user
    finally:
        user.node.destroy_node()
        rclpy.try_shutdown()
        stop_processes(proc)
        log.close()


def values(fake):
    """The last policy status's values, the lists among them parsed."""
    out = dict(fake.last_status()[2])
    for key in ('ks', 'passed', 'referring_point', 'referring_points', 'k'):
        try:
            out[key] = ast.literal_eval(out[key])
        except (KeyError, ValueError, SyntaxError):
            pass
    return out


def restart(fake):
    """Start a fresh episode (the fake arm does not move, so episodes end after ~5 s)."""
    assert fake.call(fake.reset, Trigger.Request()).success
    fake.spin_for(0.3)


def children(pid, module=b'planner_process'):
    """Pids of the planner (or `module`) processes whose parent is `pid`."""
    found = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            ppid = int(open(f'/proc/{entry}/stat').read().rsplit(')', 1)[1].split()[1])
            cmd = open(f'/proc/{entry}/cmdline', 'rb').read()
        except (OSError, ValueError, IndexError):
            continue
        if ppid == pid and module in cmd:
            found.append(int(entry))
    return found


def known_state(proc, fake, timeout=60.0):
    """The state every test starts from: the fake arm at home with its camera on and ik_node
    there, the shipped parameters, one planner and one stream process, no referring points, and
    a fresh episode (rev/reset) streaming from the measured pose; the records are emptied."""
    assert proc.poll() is None, f'policy_node exited ({proc.returncode}): {open(proc.log_path).read()[-3000:]}'
    fake.q = np.asarray(robot.HOME_Q, dtype=float)
    fake.images_on = True
    fake.set_arm_side(True)
    fake.say_ik('holding')
    fake.restore_params()
    assert fake.spin_until(lambda: len(children(proc.pid)) == 1 and len(children(proc.pid, b'stream_process')) == 1,
                           timeout), 'not one planner and one stream process'
    assert fake.call(fake.clear, Trigger.Request(), timeout).success
    end = time.monotonic() + timeout
    while not fake.call(fake.reset, Trigger.Request()).success:  # a node starting up waits for its inputs
        assert time.monotonic() < end, 'rev/reset never started an episode'
        fake.spin_for(0.5)
    t0 = time.monotonic()
    assert fake.spin_until(lambda: values(fake).get('state') == 'running' and fake.targets_since(t0) >= 3, timeout), \
        values(fake)
    fake.clear_records()
    assert fake.spin_until(lambda: fake.statuses, 5.0), 'no status after the reset'
