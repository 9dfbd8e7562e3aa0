"""Seeded generators of mixed valid and hostile messages for every subscribed topic of the arm side.

Each generator is `make(rng) -> (kind, message)`; about one message in four is valid, the rest
are what an attacker (or a broken driver) sends: NaN/inf, magnitudes that overflow (1e30 joints,
1e200 quaternions), wrong frames, names and lengths, out-of-workspace and out-of-limit values.
"""
import functools

import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from rev_ros.arm import robot

VALID_SHARE = 0.25
STATE_NAMES = list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT]
CIRCLE_CENTRE = np.array([0.25, 0.0, 0.2])
CIRCLE_RADIUS_M = 0.05


def circle_point(t: float, period_s: float = 6.0) -> np.ndarray:
    """(3,) reachable tcp position on a slow 5 cm circle at time t, m."""
    a = 2 * np.pi * t / period_s
    return CIRCLE_CENTRE + CIRCLE_RADIUS_M * np.array([np.cos(a), np.sin(a), 0.0])


def _pose(position, quat, frame=robot.BASE_FRAME) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quat)
    return msg


def _joint_state(names, position, velocity=()) -> JointState:
    msg = JointState()
    msg.name = [str(n) for n in names]
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    return msg


HOSTILE_TARGETS = ('nan', 'inf', 'quat_overflow', 'quat_huge_w', 'quat_zero', 'huge_position',
                   'outside', 'wrong_frame', 'empty_frame', 'far_random')


def target_pose(rng, t: float, quat_ok) -> tuple:
    """(kind, PoseStamped) for rev/target_pose: valid = on the circle at time t."""
    if rng.random() < VALID_SHARE:
        return 'valid', _pose(circle_point(t), quat_ok)
    kind = HOSTILE_TARGETS[rng.integers(len(HOSTILE_TARGETS))]
    p, q = circle_point(t), np.asarray(quat_ok, float)
    if kind == 'nan':
        p = p.copy()
        p[rng.integers(3)] = np.nan
    elif kind == 'inf':
        q = q.copy()
        q[rng.integers(4)] = -np.inf
    elif kind == 'quat_overflow':
        q = np.full(4, 1e200)
    elif kind == 'quat_huge_w':
        q = np.array([1e160, 0.0, 0.0, 1.0])
    elif kind == 'quat_zero':
        q = np.zeros(4)
    elif kind == 'huge_position':
        p = rng.choice([-1, 1], 3) * 10.0 ** rng.uniform(3, 300, 3)
    elif kind == 'outside':
        p = np.array([0.3, 0.0, -0.3])
    elif kind == 'far_random':  # inside the box, random orientation: often unreachable
        p, q = rng.uniform([-0.6, -0.7, 0.0], [0.7, 0.7, 0.75]), rng.normal(size=4)
    frame = {'wrong_frame': 'world', 'empty_frame': ''}.get(kind, robot.BASE_FRAME)
    return kind, _pose(p, q, frame)


HOSTILE_GRIPPER = (np.nan, np.inf, -np.inf, 1e9, -1e9, 1e308, -0.5, 5.0)


def gripper_cmd(rng) -> tuple:
    """(kind, Float64) for rev/gripper_cmd: valid = a random opening (jumps are allowed)."""
    if rng.random() < 0.4:
        return 'valid', Float64(data=float(rng.uniform(0.0, 0.08)))
    value = float(HOSTILE_GRIPPER[rng.integers(len(HOSTILE_GRIPPER))])
    return f'{value:g}', Float64(data=value)


HOSTILE_STATES = ('all_1e30', 'joint1_-1e30', 'driver_names', 'off_0.5', 'nan', 'beyond_limits',
                  'short_positions', 'duplicate_names', 'no_names', 'teleport')


def joint_state(rng, q_real, gripper: float = 0.0) -> tuple:
    """(kind, JointState) for joint_states: valid = the real state; hostile = a forged one."""
    q = np.asarray(q_real, float)
    if rng.random() < VALID_SHARE:
        return 'valid', _joint_state(STATE_NAMES, np.append(q, gripper))
    kind = HOSTILE_STATES[rng.integers(len(HOSTILE_STATES))]
    names, pos = STATE_NAMES, np.append(q, gripper)
    if kind == 'all_1e30':
        pos = np.full(7, 1e30)
    elif kind == 'joint1_-1e30':
        pos = pos.copy()
        pos[0] = -1e30
    elif kind == 'driver_names':
        names = list(robot.DRIVER_JOINT_NAMES)
    elif kind == 'off_0.5':
        pos = pos.copy()
        pos[0] += 0.5
    elif kind == 'nan':
        pos = np.full(7, np.nan)
    elif kind == 'beyond_limits':
        pos = np.append(robot.ARM_UPPER + 0.5, gripper)
    elif kind == 'short_positions':
        pos = pos[:6]
    elif kind == 'duplicate_names':
        names = ['joint1'] * 7
    elif kind == 'no_names':
        names = []
    elif kind == 'teleport':  # a plausible-looking pose far away (as after a reset elsewhere)
        pos = np.append(np.clip(q + rng.uniform(-1, 1, 6), robot.ARM_LOWER, robot.ARM_UPPER), gripper)
    return kind, _joint_state(names, pos)


HOSTILE_COMMANDS = ('nan', 'inf', 'huge', 'short', 'long', 'names_mismatch', 'beyond_limits',
                    'driver_names', 'empty')


def joint_command(rng, q_hold) -> tuple:
    """(kind, JointState) for joint_ctrl_single (the sim bridge's input): valid = near q_hold."""
    q = np.append(np.asarray(q_hold, float), 0.04)
    if rng.random() < VALID_SHARE:
        return 'valid', _joint_state([], q + np.append(rng.normal(0, 0.01, 6), 0.0))
    kind = HOSTILE_COMMANDS[rng.integers(len(HOSTILE_COMMANDS))]
    names, pos = [], q
    if kind == 'nan':
        pos = np.full(7, np.nan)
    elif kind == 'inf':
        pos = q.copy()
        pos[rng.integers(7)] = np.inf
    elif kind == 'huge':
        pos = rng.choice([-1, 1], 7) * 10.0 ** rng.uniform(3, 300, 7)
    elif kind == 'short':
        pos = q[:5]
    elif kind == 'long':
        pos = np.append(q, q)
    elif kind == 'names_mismatch':
        names = STATE_NAMES[:4]
    elif kind == 'beyond_limits':
        pos = np.append(robot.ARM_UPPER + 1.0, 1.0)
    elif kind == 'driver_names':
        names = list(robot.DRIVER_JOINT_NAMES)
    elif kind == 'empty':
        pos = []
    return kind, _joint_state(names, pos)


HOSTILE_IMAGES = ('bad_encoding', 'short_data', 'small_step', 'other_size', 'zero_size')


def color_image(rng, size: int = 16) -> tuple:
    """(kind, Image) for the colour camera topic (recorded by recorder_node): valid = size x size rgb8."""
    from sensor_msgs.msg import Image
    msg = Image(height=size, width=size, encoding='rgb8', step=3 * size)
    msg.header.frame_id = 'camera_color_optical_frame'
    data = rng.integers(0, 256, 3 * size * size, dtype=np.uint8)
    if rng.random() < VALID_SHARE:
        msg.data = data.tobytes()
        return 'valid', msg
    kind = HOSTILE_IMAGES[rng.integers(len(HOSTILE_IMAGES))]
    if kind == 'bad_encoding':
        msg.encoding = 'yuv422_wrong'
    elif kind == 'short_data':
        data = data[:size]
    elif kind == 'small_step':
        msg.step = 1
    elif kind == 'other_size':
        msg.height = msg.width = size // 2
        msg.step = 3 * (size // 2)
        data = data[:3 * (size // 2) ** 2]
    elif kind == 'zero_size':
        msg.height = msg.width = msg.step = 0
        data = data[:0]
    msg.data = data.tobytes()
    return kind, msg


HOSTILE_POINTS = ('nan', 'inf', 'huge', 'unknown_frame', 'empty_frame', 'out_of_workspace', 'under_table',
                  'burst_move')


def referring_point(rng, valid_point) -> tuple:
    """(kind, PointStamped) for referring_point: valid = near `valid_point` (3,) in base_link."""
    from geometry_msgs.msg import PointStamped
    msg = PointStamped()
    msg.header.frame_id = robot.BASE_FRAME
    p = np.asarray(valid_point, float) + rng.normal(0.0, 0.01, 3)
    kind = 'valid'
    if rng.random() >= VALID_SHARE:
        kind = HOSTILE_POINTS[rng.integers(len(HOSTILE_POINTS))]
        if kind == 'nan':
            p = np.full(3, np.nan)
        elif kind == 'inf':
            p = p.copy()
            p[rng.integers(3)] = np.inf
        elif kind == 'huge':
            p = rng.choice([-1, 1], 3) * 10.0 ** rng.uniform(3, 300, 3)
        elif kind == 'unknown_frame':
            msg.header.frame_id = 'map_of_nowhere'
        elif kind == 'empty_frame':
            msg.header.frame_id = ''
        elif kind == 'out_of_workspace':
            p = np.array([1.5, 0.0, 0.3])
        elif kind == 'under_table':
            p = np.array([0.3, 0.0, -0.2])
        elif kind == 'burst_move':  # a valid point that jumps around: coalescing must cope
            p = np.asarray(valid_point, float) + rng.uniform(-0.08, 0.08, 3)
    msg.point.x, msg.point.y, msg.point.z = (float(v) for v in p)
    return kind, msg


HOSTILE_PATHS = ('nan_pose', 'empty', 'long', 'unknown_frame', 'mixed_frames', 'huge')


LONG_PATH_POSES = 5000


def referring_path(rng, valid_point) -> tuple:
    """(kind, nav_msgs/Path) for referring_path: valid = two points near `valid_point`."""
    count, kind = 2, 'valid'
    if rng.random() >= VALID_SHARE:
        kind = HOSTILE_PATHS[rng.integers(len(HOSTILE_PATHS))]
        count = {'empty': 0, 'long': LONG_PATH_POSES}.get(kind, 3)
    if kind == 'long':  # serialised once: building 5,000 poses in Python costs ~150 ms a message
        return kind, _long_path(tuple(float(v) for v in valid_point))
    return kind, _path(kind, count, valid_point)


@functools.lru_cache(maxsize=4)
def _long_path(valid_point: tuple) -> bytes:
    """The long path as serialised CDR bytes (rclpy publishers take those as they are)."""
    from rclpy.serialization import serialize_message
    return serialize_message(_path('long', LONG_PATH_POSES, valid_point))


def _path(kind: str, count: int, valid_point):
    from nav_msgs.msg import Path
    msg = Path()
    msg.header.frame_id = 'map_of_nowhere' if kind == 'unknown_frame' else robot.BASE_FRAME
    for i in range(count):
        pose = PoseStamped()
        pose.header.frame_id = 'elsewhere' if kind == 'mixed_frames' and i == 1 else msg.header.frame_id
        p = np.asarray(valid_point, float) + np.array([0.0, 0.03 * i, 0.0])
        if kind == 'nan_pose' and i == 1:
            p = np.full(3, np.nan)
        if kind == 'huge':
            p = p * 1e200
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in p)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg
