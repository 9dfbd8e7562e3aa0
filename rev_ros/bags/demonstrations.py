"""Recorded episodes (bags) -> rev_core Demonstrations.

Time base: every stream is shifted so that t = 0 is the first joint sample. tcp poses come from
forward kinematics of the measured joints; the binary gripper (1 = closed) from the commanded
opening on joint_ctrl_single (held from the latest command at or before each joint sample),
falling back to the measured opening when the episode holds no commands.
"""
import numpy as np

from rev_core.config import LABELS
from rev_core.dataset import Demonstration
from rev_ros.arm import robot
from rev_ros.rollout.episode_log import EpisodeLog

CLOSED_FRACTION = 0.5  # closed when the opening is below this fraction of the full 0.08 m


def continuous_quaternions(quat_xyzw: np.ndarray) -> np.ndarray:
    """(T, 4) quaternions flipped so consecutive ones lie on one hemisphere (first has qw >= 0).

    Args:
        quat_xyzw: (T, 4) unit quaternions.

    Returns:
        (T, 4) same rotations, q[t] . q[t-1] >= 0 for every t.
    """
    q = np.array(quat_xyzw, np.float64, copy=True)
    if len(q) and q[0, 3] < 0:
        q[0] = -q[0]
    for t in range(1, len(q)):
        if np.dot(q[t], q[t - 1]) < 0:
            q[t] = -q[t]
    return q


def tcp_poses(kin, q: np.ndarray) -> np.ndarray:
    """(T, 7) tcp poses x y z qx qy qz qw in base_link from (T, 6) joints (rad), hemisphere-continuous."""
    poses = np.stack([kin.fk(qi).as_vector() for qi in q]) if len(q) else np.zeros((0, 7))
    poses[:, 3:] = continuous_quaternions(poses[:, 3:])
    return poses


def held_values(sample_times: np.ndarray, value_times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Zero-order hold: the latest value at or before each sample time (the first value before it).

    Args:
        sample_times: (T,) s.
        value_times: (C,) s, sorted.
        values: (C, ...) values.

    Returns:
        (T, ...) held values.
    """
    idx = np.searchsorted(value_times, sample_times, side='right') - 1
    return np.asarray(values)[np.clip(idx, 0, len(values) - 1)]


def binary_gripper(log: EpisodeLog, closed_fraction: float = CLOSED_FRACTION, at=None) -> np.ndarray:
    """1.0 where the gripper is commanded closed, else 0.0, at each joint sample (T,) or at the
    times `at` (S,) s: the latest command held, else the measured opening held."""
    threshold = closed_fraction * robot.GRIPPER_MAX_M
    if len(log.cmd_times):
        opening = held_values(log.joint_times if at is None else at, log.cmd_times, log.cmd[:, 6])
    else:
        opening = log.gripper if at is None else held_values(at, log.joint_times, log.gripper)
    return (np.asarray(opening) < threshold).astype(np.float64)


def demonstration_from_episode(log: EpisodeLog, kin, closed_fraction: float = CLOSED_FRACTION,
                               labels: str = 'measured') -> Demonstration:
    """One rev_core Demonstration from a recorded episode.

    Args:
        log: the episode (at least 2 joint samples and one frame within the joint time span).
        kin: a `PiperKinematics` (anything with fk(q6) -> Pose).
        closed_fraction: gripper closed below this fraction of the 0.08 m full opening.
        labels: 'measured' (tcp = FK of the joint states) or 'commanded' (tcp = the recorded
            /rev/target_pose targets, else FK of the recorded joint commands; gripper held from
            the commands at their stamps). The servo makes the measured path lag the commands,
            so a policy that learns the measured path and commands it lags twice.

    Returns:
        Demonstration with times (T,) s from 0, tcp (T, 7), gripper (T,) binary, image_times
        (K,) s on the same base and images (K, H, W, 3) uint8 (frames outside the joint span dropped),
        plus depth (K, H, W) m, camera_k and base_T_camera when the bag holds the depth stream,
        the camera info and /tf_static (the points encoder builds its clouds from them with
        `rev_core.pointcloud.cloud_from_frame`, the function the policy runs), and states (K, 10)
        when it holds the simulator's object poses (`privileged_states`).

    Raises:
        ValueError: too few joint samples, non-increasing times, non-finite joints, no frame
            within the span, or 'commanded' labels without recorded targets.
    """
    if labels not in LABELS:
        raise ValueError(f'labels must be one of {LABELS}, got {labels!r}')
    jt = np.asarray(log.joint_times, np.float64)
    if len(jt) < 2:
        raise ValueError(f'an episode needs >= 2 joint samples, got {len(jt)}')
    keep = np.concatenate([[True], np.diff(jt) > 0])  # drop repeated stamps
    if not np.all(np.diff(jt[keep]) > 0):
        raise ValueError('joint sample times must increase')
    if not np.all(np.isfinite(np.asarray(log.q)[keep])):
        raise ValueError('the recorded joint positions hold NaN or inf')
    t0, t1 = jt[0], jt[keep][-1]
    it = np.asarray(log.image_times, np.float64)
    in_span = (it >= t0) & (it <= t1)
    if not np.any(in_span):
        raise ValueError(f'no camera frame between the first and last joint sample ({t0:.3f}..{t1:.3f} s)')
    depth, k, base_T_camera = _depth_of(log, in_span)
    if labels == 'commanded':
        times, tcp, gripper = _commanded(log, closed_fraction, kin)
    else:
        times, tcp = jt[keep], tcp_poses(kin, np.asarray(log.q)[keep])
        gripper = binary_gripper(log, closed_fraction)[keep]
    return Demonstration(times=times - t0, tcp=tcp, gripper=gripper,
                         image_times=it[in_span] - t0, images=np.asarray(log.rgb)[in_span],
                         depth=depth, camera_k=k, base_T_camera=base_T_camera,
                         states=privileged_states(log, it[in_span]))


def privileged_states(log: EpisodeLog, times: np.ndarray) -> np.ndarray | None:
    """(K, 10) the DIAGNOSTIC state at each time: the latest recorded object pose (7) and the
    goal centre from metadata['goal_position'] (3, zeros without a goal); None when the bag holds
    no /sim/object_pose (only simulated demonstrations do).

    Args:
        log: the episode.
        times: (K,) s on the log's own time base (the frame stamps).
    """
    if log.object_poses is None or not len(log.object_poses):
        return None
    poses = held_values(np.asarray(times), np.asarray(log.object_times), np.asarray(log.object_poses, np.float64))
    goal = log.metadata.get('goal_position') if isinstance(log.metadata, dict) else None
    goal = np.zeros(3) if goal is None else np.asarray(goal, np.float64)
    return np.concatenate([poses, np.broadcast_to(goal, (len(poses), 3))], axis=1)


def _commanded(log: EpisodeLog, closed_fraction: float, kin) -> tuple:
    """(times (S,), tcp (S, 7), gripper (S,)) of the commanded motion: the recorded tcp targets when
    the bag has them, else forward kinematics of the recorded joint commands (the leader arm in
    teleoperation, or whatever drove joint_ctrl_single); repeated stamps dropped."""
    from_joints = log.targets is None or len(log.targets) < 2
    if not from_joints:
        tt, values = np.asarray(log.target_times, np.float64), np.asarray(log.targets, np.float64)
    elif len(log.cmd_times) >= 2:
        tt, values = np.asarray(log.cmd_times, np.float64), np.asarray(log.cmd, np.float64)
    else:
        raise ValueError('commanded labels need joint commands (joint_ctrl_single, or the leader arm) or '
                         'the /rev/target_pose stream; this bag has neither (train with labels: measured)')
    keep = np.concatenate([[True], np.diff(tt) > 0])
    tt, values = tt[keep], values[keep]
    if not np.all(np.diff(tt) > 0) or not np.all(np.isfinite(values)):
        raise ValueError('command stamps must increase and commands be finite')
    if from_joints:
        return tt, tcp_poses(kin, values[:, :6]), binary_gripper(log, closed_fraction, at=tt)
    tcp = values.copy()
    tcp[:, 3:] /= np.linalg.norm(tcp[:, 3:], axis=1, keepdims=True)
    tcp[:, 3:] = continuous_quaternions(tcp[:, 3:])
    return tt, tcp, binary_gripper(log, closed_fraction, at=tt)


def _depth_of(log: EpisodeLog, in_span: np.ndarray) -> tuple:
    """(depth (K, H, W) m, K (3, 3), base_T_camera (4, 4)) of the kept frames, or Nones when the
    episode holds no depth stream or no camera model (camera info + /tf_static)."""
    if log.depth is None or log.camera is None or len(log.depth) != len(log.image_times) \
            or not np.all(np.isfinite(log.camera.base_T_camera)):
        return None, None, None
    return (np.asarray(log.depth, np.float32)[in_span], np.asarray(log.camera.k, np.float64),
            np.asarray(log.camera.base_T_camera, np.float64))


def demonstrations_from_episodes(logs, kin=None, labels: str = 'measured') -> list:
    """Demonstrations of several episodes (one PiperKinematics shared when `kin` is None)."""
    if kin is None:
        from rev_ros.arm.kinematics import PiperKinematics
        kin = PiperKinematics()
    return [demonstration_from_episode(log, kin, labels=labels) for log in logs]


def _base_task(name: str) -> str:
    return name[:-len('-via')] if name.endswith('-via') else name


def _skip_reason(log: EpisodeLog, task: str | None, include_failed: bool) -> str | None:
    """Why an episode should not train `task` (None = use it)."""
    recorded = log.metadata.get('task') or ''
    if task and recorded and _base_task(recorded) != _base_task(task):
        return f'recorded for task {recorded!r}, not {task!r}'
    if not include_failed and log.metadata.get('success') is False:
        return 'the episode failed (metadata success = false)'
    return None


def demonstrations_from_bags(directory, task: str | None = None, include_failed: bool = False,
                             warn=print, kin=None, recover: bool = False, labels: str = 'measured',
                             profile=None, rule=None, report=None) -> tuple:
    """Load every bag under `directory`, split session bags into episodes, convert the usable ones.

    A bag is used whole or not at all: an unreadable bag, one that matches no bag profile, or one
    with an episode that cannot be converted is skipped with one warning line naming it.
    Episodes of another task and failed episodes (unless include_failed) are left out.

    Args:
        directory: folder of bag directories.
        task: task being trained (episodes recorded for another task are skipped); None = any.
        include_failed: keep episodes whose metadata says success = false.
        warn: callable receiving one warning line per skipped bag.
        kin: PiperKinematics to share (built when None).
        recover: passed to `read_episodes` (index bags without metadata, salvage unclosed MCAP).
        labels: 'measured' or 'commanded' (see `demonstration_from_episode`).
        profile: bag profile (name, path or BagProfile); None matches each bag to a shipped one.
        rule: `SplitRule` for session bags (None: split at episode markers only).
        report: callable receiving the line saying where a bag was cut (default: `warn`).

    Returns:
        (demos: list[Demonstration], used: list[str] bag paths (a split bag once per episode),
        skipped: dict bag path -> reason).
    """
    from rev_ros.bags import BagError, find_bags
    from rev_ros.bags.read import read_episodes
    if kin is None:
        from rev_ros.arm.kinematics import PiperKinematics
        kin = PiperKinematics()
    demos, used, skipped = [], [], {}
    for bag in find_bags(directory):
        try:
            logs = read_episodes(bag, recover=recover, profile=profile, rule=rule, report=report or warn)
            if not logs:
                raise ValueError('no episode long enough after splitting')
            kept = [log for log in logs if _skip_reason(log, task, include_failed) is None]
            reason = None if kept else _skip_reason(logs[0], task, include_failed)
            converted = [demonstration_from_episode(log, kin, labels=labels) for log in kept]
        except BagError as err:
            reason = err.reason
        except ValueError as err:
            reason = f'cannot convert: {err}'
        if reason is not None:
            skipped[str(bag)] = reason
            warn(f'warning: skipping bag {bag}: {reason}')
            continue
        demos += converted
        used += [str(bag)] * len(converted)
    return demos, used, skipped
