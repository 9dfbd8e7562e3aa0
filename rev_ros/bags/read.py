"""Read episode bags back into `EpisodeLog`s, with clear errors for bags that cannot be used."""
import fnmatch
import json
import logging
import os
import sqlite3
from pathlib import Path

import numpy as np
import yaml
from rosbags.rosbag2 import Reader

from rev_ros.bags import layout, messages
from rev_ros.bags.errors import BadMessageError, BagError, CorruptBagError, MissingTopicError, WrongRobotError
from rev_ros.bags.mcap_recovery import scan_mcap
from rev_ros.rollout.episode_log import CameraModel, EpisodeLog

STORAGE_PATTERNS = ('*.db3', '*.mcap')
KEY_SKIPPED = 'skipped_messages'  # metadata entry: {topic: count} of malformed messages left out
_log = logging.getLogger(__name__)


def storage_files(bag_dir: Path) -> list:
    """The .db3 / .mcap files of a bag directory, sorted."""
    return sorted(p for pattern in STORAGE_PATTERNS for p in bag_dir.glob(pattern))


def find_bags(directory) -> list:
    """Every bag directory at or below `directory` (holding metadata.yaml or a storage file), sorted.

    Symbolic links to bag directories are followed (a training set picked out of a larger folder
    by links), each real directory once."""
    root = Path(directory)
    if not root.is_dir():
        raise FileNotFoundError(f'no such directory: {root}')
    found, seen = set(), set()
    for here, dirs, files in os.walk(root, followlinks=True):
        real = os.path.realpath(here)
        if real in seen:  # a link loop, or two links to one bag
            dirs[:] = []
            continue
        seen.add(real)
        if any(f == 'metadata.yaml' or fnmatch.fnmatch(f, pat) for f in files for pat in STORAGE_PATTERNS):
            found.add(Path(here))
    return sorted(found)


def _roll_back_hot_journal(bag_dir: Path) -> None:
    """Let sqlite roll back a transaction left open by a killed writer (rosbags reads immutable)."""
    for db in bag_dir.glob('*.db3'):
        if Path(f'{db}-journal').exists():
            try:
                with sqlite3.connect(db) as conn:
                    conn.execute('SELECT count(*) FROM sqlite_master').fetchall()  # rolls a hot journal back
            except sqlite3.Error:
                pass  # the reader reports the damage


def _check_metadata_text(bag_dir: Path) -> None:
    """CorruptBagError naming metadata.yaml when it is not text YAML (binary garbage)."""
    path = bag_dir / 'metadata.yaml'
    try:
        yaml.safe_load(path.read_text(encoding='utf-8'))
    except (UnicodeDecodeError, ValueError) as err:
        raise CorruptBagError(bag_dir, f'{path.name} is not text ({_describe(err)}); move it away and '
                              f'read with recover=True to index the storage file') from err
    except (OSError, yaml.YAMLError):
        pass  # unreadable or invalid YAML: the reader reports it with its own words


def _open_reader(bag_dir: Path, recover: bool) -> Reader:
    if not bag_dir.is_dir():
        raise CorruptBagError(bag_dir, 'is not a rosbag2 directory')
    _roll_back_hot_journal(bag_dir)
    if (bag_dir / 'metadata.yaml').exists():
        _check_metadata_text(bag_dir)
    target = bag_dir
    if not (bag_dir / 'metadata.yaml').exists():
        files = storage_files(bag_dir)
        if not recover or not files:
            hint = ' (read it with recover=True to index the storage file)' if files else ''
            raise CorruptBagError(bag_dir, f'metadata.yaml is missing{hint}')
        target = files[0]
    try:
        reader = Reader(target)
        reader.open()
    except Exception as err:  # rosbags raises ReaderError, OSError, apsw errors, ...
        raise CorruptBagError(bag_dir, f'cannot open {_storage_names(bag_dir)}: {_describe(err)}') from err
    return reader


def _storage_names(bag_dir: Path) -> str:
    return ', '.join(p.name for p in storage_files(bag_dir)) or 'it (no .db3/.mcap file)'


def _describe(err: Exception) -> str:
    """One-line reason, with a hint for the usual cause of each rosbags error."""
    text = ' '.join(str(err).split())
    text = text if len(text) <= 240 else text[:237] + '...'
    if 'end magic' in text:
        text += ' (the .mcap file is truncated or its writer never closed it; recover=True salvages it)'
    elif 'malformed' in text or 'not a database' in text:
        text += ' (the .db3 file is truncated or not an sqlite3 database)'
    return text


def _load_raw(bag_dir: Path, recover: bool) -> tuple:
    """(custom_data, topics present, [(topic, msgtype, cdr bytes)]) of the layout's topics."""
    try:
        reader = _open_reader(bag_dir, recover)
    except CorruptBagError as err:
        mcaps = sorted(bag_dir.glob('*.mcap'))
        if not (recover and mcaps) or 'metadata.yaml is not text' in err.reason:
            raise
        return _salvage_mcap(bag_dir, mcaps[0])
    try:
        custom = _custom_data(reader)
        wanted = [c for c in reader.connections if c.topic in layout.TOPIC_TYPES]
        records = [(c.topic, c.msgtype, raw) for c, _t, raw in reader.messages(connections=wanted)]
    except Exception as err:
        raise CorruptBagError(bag_dir, f'cannot read messages: {_describe(err)}') from err
    finally:
        reader.close()
    return custom, {c.topic for c in wanted}, records


def _salvage_mcap(bag_dir: Path, path: Path) -> tuple:
    """The complete chunks of an unclosed .mcap, with the custom_data of a stale metadata.yaml."""
    try:
        found = scan_mcap(path)
    except (OSError, ValueError) as err:
        raise CorruptBagError(bag_dir, f'cannot salvage {path.name}: {err}') from err
    records = [(topic, msgtype, raw) for topic, msgtype, _t, raw in found if topic in layout.TOPIC_TYPES]
    return _metadata_yaml_custom(bag_dir), {r[0] for r in records}, records


def _metadata_yaml_custom(bag_dir: Path) -> dict:
    try:
        info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        return dict(info.get('custom_data') or {})
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return {}


def _deserialize(bag_dir: Path, present: set, records: list, skipped: dict) -> dict:
    """topic -> list of deserialised messages; checks types and the required topics.

    A message whose bytes do not decode is left out and counted in `skipped` (topic -> count);
    a topic in which no message decodes makes the bag corrupt.
    """
    streams = {topic: [] for topic in layout.TOPIC_TYPES}
    first_error = {}
    for topic, msgtype, raw in records:
        if msgtype != layout.TOPIC_TYPES[topic]:
            raise BadMessageError(bag_dir, f'{topic} has type {msgtype}, expected {layout.TOPIC_TYPES[topic]}')
        try:
            streams[topic].append(messages.deserialize(raw, msgtype))
        except Exception as err:  # rosbags raises struct / index / value errors on bad CDR
            skipped[topic] = skipped.get(topic, 0) + 1
            first_error.setdefault(topic, err)
    for topic, err in first_error.items():
        if not streams[topic]:
            raise CorruptBagError(bag_dir, f'cannot decode any {topic} message: {_describe(err)}') from err
    for topic in layout.REQUIRED_TOPICS:
        if not streams[topic]:
            raise MissingTopicError(bag_dir, f'has no {topic} messages' if topic in present else f'has no {topic}')
    return streams


def _sorted_by_stamp(msgs: list) -> tuple:
    times = np.array([messages.stamp_seconds(m) for m in msgs], np.float64)
    order = np.argsort(times, kind='stable')
    return times[order], [msgs[i] for i in order]


def _joint_problem(msg) -> str:
    """Why a JointState cannot be used ('' when it can)."""
    names = list(msg.name)
    if not set(layout.ARM_JOINTS) <= set(names):
        return (f'joint names {names} are not the PiPER joints '
                f'{layout.ARM_JOINTS[0]}..{layout.ARM_JOINTS[-1]}')
    if len(msg.position) != len(names):
        return f'{len(names)} names but {len(msg.position)} positions'
    return ''


def _usable(bag_dir: Path, topic: str, msgs: list, problem, skipped: dict, error=BadMessageError) -> list:
    """The messages `problem(msg)` finds nothing wrong with; the others are counted in `skipped`.

    When every message has a problem the bag is unusable: `error` with the first problem.
    """
    good = [m for m in msgs if not problem(m)]
    if msgs and not good:
        raise error(bag_dir, f'{topic}: {problem(msgs[0])}')
    if len(good) < len(msgs):
        skipped[topic] = skipped.get(topic, 0) + len(msgs) - len(good)
    return good


def _joint_arrays(bag_dir: Path, msgs: list, skipped: dict) -> tuple:
    """(times (T,), q (T, 6), qd (T, 6), gripper (T,)) from JointState messages, by name.

    Malformed messages (wrong names, names and positions of different lengths) are skipped and
    counted in `skipped`; when all are malformed: WrongRobotError / BadMessageError.
    """
    error = WrongRobotError if msgs and 'are not the PiPER' in _joint_problem(msgs[0]) else BadMessageError
    msgs = _usable(bag_dir, layout.JOINT_STATES, msgs, _joint_problem, skipped, error)
    times, msgs = _sorted_by_stamp(msgs)
    q, qd, grip = np.zeros((len(msgs), 6)), np.zeros((len(msgs), 6)), np.zeros(len(msgs))
    for i, msg in enumerate(msgs):
        names = list(msg.name)
        index = {n: k for k, n in enumerate(names)}
        arm = [index[n] for n in layout.ARM_JOINTS]
        q[i] = msg.position[arm]
        if len(msg.velocity) == len(names):
            qd[i] = msg.velocity[arm]
        grip[i] = _gripper_opening(msg.position, index)
    return times, q, qd, grip


def _gripper_opening(position, index: dict) -> float:
    """Total opening in m: the `gripper` entry, else the two finger joints together."""
    if layout.GRIPPER_JOINT in index:
        return float(position[index[layout.GRIPPER_JOINT]])
    if all(f in index for f in layout.FINGER_JOINTS):
        return float(sum(abs(position[index[f]]) for f in layout.FINGER_JOINTS))
    return float('nan')


def _command_problem(msg) -> str:
    return '' if len(msg.position) >= 7 else f'{len(msg.position)} positions, expected 7'


def _command_arrays(bag_dir: Path, msgs: list, skipped: dict) -> tuple:
    """(times (C,), cmd (C, 7)) from joint_ctrl_single messages (short ones skipped and counted)."""
    msgs = _usable(bag_dir, layout.JOINT_CTRL_SINGLE, msgs, _command_problem, skipped)
    if not msgs:
        return np.zeros(0), np.zeros((0, 7))
    times, msgs = _sorted_by_stamp(msgs)
    return times, np.stack([np.asarray(m.position[:7], np.float64) for m in msgs])


def _pose_arrays(bag_dir: Path, topic: str, msgs: list, skipped: dict) -> tuple:
    """(times (S,), poses (S, 7)) from a PoseStamped stream, or (None, None) without any.

    Poses with a non-finite value or a quaternion far from unit length are skipped and counted."""
    if not msgs:
        return None, None

    def problem(msg):
        pose = messages.pose7(msg)
        if not np.all(np.isfinite(pose)):
            return 'non-finite pose'
        return '' if abs(np.linalg.norm(pose[3:]) - 1.0) < 1e-3 else 'pose quaternion is not unit length'
    msgs = _usable(bag_dir, topic, msgs, problem, skipped)
    times, msgs = _sorted_by_stamp(msgs)
    return times, np.stack([messages.pose7(m) for m in msgs])


def _decoded(decode, msg):
    """(frame, '') or (None, reason)."""
    try:
        return decode(msg), ''
    except ValueError as err:
        return None, str(err)


def _image_stack(bag_dir: Path, topic: str, msgs: list, decode, skipped: dict) -> tuple:
    """(times (K,), frames (K, H, W[, 3])): frames that do not decode, or whose size is not the
    most common one, are skipped and counted; none left -> BadMessageError."""
    times, msgs = _sorted_by_stamp(msgs)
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


def _camera_model(streams: dict, custom: dict) -> CameraModel | None:
    infos = streams[layout.COLOR_CAMERA_INFO]
    if not infos:
        return None
    info = infos[0]
    extr = json.loads(custom[layout.KEY_CAMERA]) if layout.KEY_CAMERA in custom else None
    if extr is not None:
        base_T_camera = np.asarray(extr['base_T_camera'], np.float64)
    elif streams[layout.TF_STATIC]:
        base_T_camera = _tf_matrix(streams[layout.TF_STATIC][0].transforms[0].transform)
    else:
        base_T_camera = np.full((4, 4), np.nan)  # extrinsics were not recorded
    return CameraModel(width=int(info.width), height=int(info.height),
                       k=np.asarray(info.k, np.float64).reshape(3, 3), base_T_camera=base_T_camera,
                       frame_id=info.header.frame_id or CameraModel.frame_id)


def _tf_matrix(transform) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    r = transform.rotation
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    m[:3, 3] = [transform.translation.x, transform.translation.y, transform.translation.z]
    return m


def _custom_data(reader: Reader) -> dict:
    return dict(getattr(reader.storage, 'metadata').custom or {})


def read_episode(bag_dir, recover: bool = False) -> EpisodeLog:
    """Read one episode bag.

    Args:
        bag_dir: the rosbag2 directory.
        recover: when metadata.yaml is missing, index the storage file itself (the episode
            metadata and camera extrinsics kept in custom_data are then lost); when an .mcap
            was never closed (writer killed), salvage its complete chunks.

    Returns:
        The EpisodeLog, streams sorted by header stamp (s), joints taken by name. Single
        malformed joint-state / command messages (or ones whose bytes do not decode) are left
        out with a logged warning and counted in metadata['skipped_messages'] ({topic: count}).

    Raises:
        CorruptBagError: missing/garbled metadata or storage file, truncated storage.
        MissingTopicError: no /joint_states or no /camera/color/image_raw.
        WrongRobotError: /joint_states lacks joint1..joint6.
        BadMessageError: every message of a stream is malformed (inconsistent arrays,
            unsupported image encodings).
    """
    bag_dir = Path(bag_dir)
    custom, present, records = _load_raw(bag_dir, recover)
    skipped = {}
    streams = _deserialize(bag_dir, present, records, skipped)
    jt, q, qd, grip = _joint_arrays(bag_dir, streams[layout.JOINT_STATES], skipped)
    ct, cmd = _command_arrays(bag_dir, streams[layout.JOINT_CTRL_SINGLE], skipped)
    tt, targets = _pose_arrays(bag_dir, layout.TARGET_POSE, streams[layout.TARGET_POSE], skipped)
    ot, objects = _pose_arrays(bag_dir, layout.OBJECT_POSE, streams[layout.OBJECT_POSE], skipped)
    it, rgb = _image_stack(bag_dir, layout.COLOR_IMAGE, streams[layout.COLOR_IMAGE], messages.decode_color,
                           skipped)
    depth = None
    if streams[layout.DEPTH_IMAGE]:
        dt, depth = _image_stack(bag_dir, layout.DEPTH_IMAGE, streams[layout.DEPTH_IMAGE],
                                 messages.decode_depth, skipped)
        if {layout.COLOR_IMAGE, layout.DEPTH_IMAGE} & set(skipped):  # keep the pairs both have
            common, ic, idp = np.intersect1d(it, dt, return_indices=True)
            it, rgb, depth = common, rgb[ic], depth[idp]
    try:
        metadata = json.loads(custom.get(layout.KEY_EPISODE, '{}'))
        camera = _camera_model(streams, custom)
    except (ValueError, KeyError, TypeError) as err:
        raise CorruptBagError(bag_dir, f'bad custom_data entry: {err}') from err
    if skipped:
        metadata = {**metadata, KEY_SKIPPED: dict(skipped)} if isinstance(metadata, dict) else metadata
        _log.warning('bag %s: skipped malformed messages %s', bag_dir, skipped)
    return EpisodeLog(joint_times=jt, q=q, qd=qd, gripper=grip, cmd_times=ct, cmd=cmd,
                      image_times=it, rgb=rgb, depth=depth, camera=camera, metadata=metadata,
                      target_times=tt, targets=targets, object_times=ot, object_poses=objects)


def load_episodes(directory, skip_bad: bool = True, recover: bool = False) -> tuple:
    """Load every bag at or below `directory`, in sorted path order.

    Args:
        directory: a folder of bag directories (or one bag directory).
        skip_bad: collect the errors of unusable bags and go on; False raises the first.
        recover: passed to `read_episode`.

    Returns:
        (episodes: list[EpisodeLog], errors: list[BagError]).
    """
    episodes, errors = [], []
    for bag in find_bags(directory):
        try:
            episodes.append(read_episode(bag, recover=recover))
        except BagError as err:
            if not skip_bad:
                raise
            errors.append(err)
    return episodes, errors
