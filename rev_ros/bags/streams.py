"""Deserialised bag messages -> the arrays of an EpisodeLog (joints by name, images decoded).

Single malformed messages are left out and counted in `skipped` ({topic: count}); a stream in
which every message is malformed makes the bag unusable, with the first problem as the reason.
"""
import numpy as np

from rev_ros.bags import layout, messages
from rev_ros.bags.errors import BadMessageError, WrongRobotError

VENDOR_ARM = tuple(f'joint{i}' for i in range(6))  # piper_ros joint_states_single: joint0..joint5
VENDOR_GRIPPER = 'joint6'  # ... and joint6 = the gripper opening, m


def sorted_by_stamp(msgs: list) -> tuple:
    """(times (N,) s, messages) sorted by header stamp (stable)."""
    times = np.array([messages.stamp_seconds(m) for m in msgs], np.float64)
    order = np.argsort(times, kind='stable')
    return times[order], [msgs[i] for i in order]


def joint_naming(names, wanted: str) -> str:
    """'rev' or 'vendor' for a JointState's names ('' when neither fits); `wanted` may force one."""
    names = set(names)
    vendor = set(VENDOR_ARM) <= names
    rev = set(layout.ARM_JOINTS) <= names and 'joint0' not in names
    if wanted == 'vendor':
        return 'vendor' if vendor else ''
    if wanted == 'rev':
        return 'rev' if rev else ''
    return 'vendor' if vendor else 'rev' if rev else ''


def _joint_problem(msg, naming: str) -> str:
    names = list(msg.name)
    if not joint_naming(names, naming):
        want = {'rev': 'joint1..joint6', 'vendor': 'joint0..joint5'}.get(naming, 'joint1..joint6 or joint0..joint5')
        return f'joint names {names} are not the PiPER joints {want}'
    if len(msg.position) != len(names):
        return f'{len(names)} names but {len(msg.position)} positions'
    return ''


def usable(bag_dir, topic: str, msgs: list, problem, skipped: dict, error=BadMessageError) -> list:
    """The messages `problem(msg)` finds nothing wrong with; the others are counted in `skipped`."""
    good = [m for m in msgs if not problem(m)]
    if msgs and not good:
        raise error(bag_dir, f'{topic}: {problem(msgs[0])}')
    if len(good) < len(msgs):
        skipped[topic] = skipped.get(topic, 0) + len(msgs) - len(good)
    return good


def joint_arrays(bag_dir, topic: str, msgs: list, skipped: dict, naming: str = 'auto') -> tuple:
    """(times (T,), q (T, 6), qd (T, 6), gripper (T,)) from JointState messages, by name.

    Args:
        naming: 'rev' (joint1..joint6 + `gripper` or the finger joints joint7/joint8), 'vendor'
            (joint0..joint5 + joint6 = opening, piper_ros) or 'auto' (vendor when joint0 is named).
    """
    def problem(m):
        return _joint_problem(m, naming)
    error = WrongRobotError if msgs and 'are not the PiPER' in problem(msgs[0]) else BadMessageError
    msgs = usable(bag_dir, topic, msgs, problem, skipped, error)
    times, msgs = sorted_by_stamp(msgs)
    q, qd, grip = np.zeros((len(msgs), 6)), np.zeros((len(msgs), 6)), np.zeros(len(msgs))
    for i, msg in enumerate(msgs):
        names = list(msg.name)
        index = {n: k for k, n in enumerate(names)}
        vendor = joint_naming(names, naming) == 'vendor'
        arm = [index[n] for n in (VENDOR_ARM if vendor else layout.ARM_JOINTS)]
        q[i] = msg.position[arm]
        if len(msg.velocity) == len(names):
            qd[i] = msg.velocity[arm]
        grip[i] = float(msg.position[index[VENDOR_GRIPPER]]) if vendor and VENDOR_GRIPPER in index \
            else _gripper_opening(msg.position, index)
    return times, q, qd, grip


def _gripper_opening(position, index: dict) -> float:
    """Total opening in m: the `gripper` entry, else the two finger joints together."""
    if layout.GRIPPER_JOINT in index:
        return float(position[index[layout.GRIPPER_JOINT]])
    if all(f in index for f in layout.FINGER_JOINTS):
        return float(sum(abs(position[index[f]]) for f in layout.FINGER_JOINTS))
    return float('nan')


def _command_problem(msg) -> str:
    if len(msg.position) < 7:
        return f'{len(msg.position)} positions, expected 7'
    return '' if np.all(np.isfinite(np.asarray(msg.position[:7], np.float64))) else 'non-finite positions'


def command_arrays(bag_dir, topic: str, msgs: list, skipped: dict) -> tuple:
    """(times (C,), cmd (C, 7)) from joint command messages: 7 positions in the order of the
    vendor's joint_ctrl_single, joint1..joint6 rad then the gripper opening m."""
    msgs = usable(bag_dir, topic, msgs, _command_problem, skipped)
    if not msgs:
        return np.zeros(0), np.zeros((0, 7))
    times, msgs = sorted_by_stamp(msgs)
    return times, np.stack([np.asarray(m.position[:7], np.float64) for m in msgs])


def pose_arrays(bag_dir, topic: str, msgs: list, skipped: dict) -> tuple:
    """(times (S,), poses (S, 7)) from a PoseStamped stream, or (None, None) without any."""
    if not msgs:
        return None, None

    def problem(msg):
        pose = messages.pose7(msg)
        if not np.all(np.isfinite(pose)):
            return 'non-finite pose'
        return '' if abs(np.linalg.norm(pose[3:]) - 1.0) < 1e-3 else 'pose quaternion is not unit length'
    msgs = usable(bag_dir, topic, msgs, problem, skipped)
    times, msgs = sorted_by_stamp(msgs)
    return times, np.stack([messages.pose7(m) for m in msgs])


def _decoded(decode, msg):
    try:
        return decode(msg), ''
    except ValueError as err:
        return None, str(err)


def image_stack(bag_dir, topic: str, msgs: list, decode, skipped: dict) -> tuple:
    """(times (K,), frames (K, H, W[, 3])): frames that do not decode, or whose size is not the
    most common one, are skipped and counted; none left -> BadMessageError."""
    times, msgs = sorted_by_stamp(msgs)
    decoded = [_decoded(decode, m) for m in msgs]
    shapes = [f.shape for f, _ in decoded if f is not None and f.size]
    if not shapes:
        reason = next((r for _, r in decoded if r), 'every frame is empty')
        raise BadMessageError(bag_dir, f'{topic}: {reason}')
    shape = max(set(shapes), key=shapes.count)
    keep = [i for i, (f, _) in enumerate(decoded) if f is not None and f.shape == shape]
    if len(keep) < len(msgs):
        skipped[topic] = skipped.get(topic, 0) + len(msgs) - len(keep)
    return times[keep], np.stack([decoded[i][0] for i in keep])


def marker_times(msgs: list, log_times: list) -> tuple:
    """(times (M,) s, values (M,) bool) of an episode-marker stream: a Bool's data, True for an
    Empty. Empty has no header, so its log time (receive time) is used; Bool likewise."""
    values = [bool(getattr(m, 'data', True)) for m in msgs]
    times = np.asarray(log_times, np.float64)
    order = np.argsort(times, kind='stable')
    return times[order], np.asarray(values, bool)[order]
