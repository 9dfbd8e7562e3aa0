"""Read bags back into `EpisodeLog`s through a bag profile, with clear errors for bags that cannot be used."""
import fnmatch
import json
import logging
import os
import sqlite3
from pathlib import Path

import numpy as np
import yaml
from rosbags.rosbag2 import Reader

from rev_ros.bags import layout, messages, profiles, streams
from rev_ros.bags.camera import camera_model
from rev_ros.bags.errors import BagError, CorruptBagError, MissingTopicError
from rev_ros.bags.mcap_recovery import scan_mcap
from rev_ros.bags.profiles import BagProfile
from rev_ros.bags.split import SplitRule, split_log
from rev_ros.rollout.episode_log import EpisodeLog

STORAGE_PATTERNS = ('*.db3', '*.mcap')
KEY_SKIPPED = 'skipped_messages'  # metadata entry: {topic: count} of malformed messages left out
KEY_PROFILE = 'bag_profile'  # metadata entry: the name of the profile the bag was read with
KEY_EXTRINSICS = 'extrinsics'  # metadata entry: where the camera pose came from ('' = nowhere)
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


def _connections(reader) -> dict:
    return {c.topic: c.msgtype for c in reader.connections}


def _choose_profile(bag_dir: Path, bag_topics: dict, profile, marker_topic=None) -> BagProfile:
    """The given profile (when it covers the required streams) or the best shipped match, with
    `marker_topic` as its episode-marker stream when given."""
    if profile is not None:
        lacks = profile.missing(bag_topics)
        if lacks:
            raise MissingTopicError(bag_dir, f'lacks {"; ".join(lacks)} of bag profile {profile.name!r}')
    else:
        profile, missing = profiles.match_profile(bag_topics)
        if profile is None:
            raise MissingTopicError(bag_dir, profiles.no_match_line(bag_topics, missing))
    return profile.with_marker(marker_topic) if marker_topic else profile


def _load_raw(bag_dir: Path, recover: bool, profile, marker_topic=None) -> tuple:
    """(custom_data, profile, {stream: Source}, [(stream, cdr bytes, log time ns)]) of a bag."""
    try:
        reader = _open_reader(bag_dir, recover)
    except CorruptBagError as err:
        mcaps = sorted(bag_dir.glob('*.mcap'))
        if not (recover and mcaps) or 'metadata.yaml is not text' in err.reason:
            raise
        return _salvage_mcap(bag_dir, mcaps[0], profile, marker_topic)
    try:
        bag_topics = _connections(reader)
        chosen = _choose_profile(bag_dir, bag_topics, profile, marker_topic)
        sources = chosen.resolve(bag_topics)
        by_topic = {s.topic: stream for stream, s in sources.items()}
        custom = _custom_data(reader)
        wanted = [c for c in reader.connections
                  if by_topic.get(c.topic) and c.msgtype == sources[by_topic[c.topic]].type]
        records = [(by_topic[c.topic], raw, t) for c, t, raw in reader.messages(connections=wanted)]
    except BagError:
        raise
    except Exception as err:
        raise CorruptBagError(bag_dir, f'cannot read messages: {_describe(err)}') from err
    finally:
        reader.close()
    return custom, chosen, sources, records


def bag_topics(bag_dir, recover: bool = False) -> dict:
    """{topic: message type} of a bag (its connections), for profile matching and reports."""
    bag_dir = Path(bag_dir)
    reader = _open_reader(bag_dir, recover)
    try:
        return _connections(reader)
    finally:
        reader.close()


def _salvage_mcap(bag_dir: Path, path: Path, profile, marker_topic=None) -> tuple:
    """The complete chunks of an unclosed .mcap, with the custom_data of a stale metadata.yaml."""
    try:
        found = scan_mcap(path)
    except (OSError, ValueError) as err:
        raise CorruptBagError(bag_dir, f'cannot salvage {path.name}: {err}') from err
    topics = {topic: msgtype for topic, msgtype, _t, _raw in found}
    chosen = _choose_profile(bag_dir, topics, profile, marker_topic)
    sources = chosen.resolve(topics)
    by_topic = {s.topic: stream for stream, s in sources.items()}
    records = [(by_topic[topic], raw, t) for topic, msgtype, t, raw in found
               if topic in by_topic and msgtype == sources[by_topic[topic]].type]
    return _metadata_yaml_custom(bag_dir), chosen, sources, records


def _metadata_yaml_custom(bag_dir: Path) -> dict:
    try:
        info = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        return dict(info.get('custom_data') or {})
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError):
        return {}


def _deserialize(bag_dir: Path, sources: dict, records: list, skipped: dict) -> tuple:
    """(stream -> deserialised messages, stream -> log times s); undecodable messages are counted
    in `skipped` by topic, and a stream in which none decodes makes the bag corrupt."""
    streams = {s: [] for s in profiles.STREAMS}
    log_times = {s: [] for s in profiles.STREAMS}
    first_error = {}
    for stream, raw, t in records:
        source = sources[stream]
        try:
            streams[stream].append(messages.deserialize(raw, source.type))
            log_times[stream].append(t * 1e-9)
        except Exception as err:  # rosbags raises struct / index / value errors on bad CDR
            skipped[source.topic] = skipped.get(source.topic, 0) + 1
            first_error.setdefault(stream, err)
    for stream, err in first_error.items():
        if not streams[stream]:
            raise CorruptBagError(bag_dir, f'cannot decode any {sources[stream].topic} message: '
                                  f'{_describe(err)}') from err
    for stream in profiles.REQUIRED:
        if not streams[stream]:
            raise MissingTopicError(bag_dir, f'has no {sources[stream].topic} messages')
    return streams, log_times


def _color_decoder(source):
    return messages.decode_compressed if source.type == profiles.COMPRESSED_IMAGE_TYPE else messages.decode_color


def _custom_data(reader: Reader) -> dict:
    return dict(getattr(reader.storage, 'metadata').custom or {})


def read_session(bag_dir, recover: bool = False, profile=None, marker_topic: str | None = None) -> tuple:
    """(EpisodeLog of the whole bag, marker (times, values) or None, the profile used).

    See `read_episode` for the arguments and errors; `marker_topic` replaces the profile's."""
    bag_dir = Path(bag_dir)
    if isinstance(profile, (str, Path)):
        profile = profiles.load_profile(profile)
    custom, chosen, sources, records = _load_raw(bag_dir, recover, profile, marker_topic)
    skipped = {}
    s, log_times = _deserialize(bag_dir, sources, records, skipped)
    topic = {stream: src.topic for stream, src in sources.items()}
    jt, q, qd, grip = streams.joint_arrays(bag_dir, topic[profiles.JOINT_STATES], s[profiles.JOINT_STATES],
                                           skipped, chosen.joint_names)
    ct, cmd = streams.command_arrays(bag_dir, topic.get(profiles.JOINT_COMMANDS), s[profiles.JOINT_COMMANDS],
                                     skipped)
    tt, targets = streams.pose_arrays(bag_dir, topic.get(profiles.TARGETS), s[profiles.TARGETS], skipped)
    ot, objects = streams.pose_arrays(bag_dir, topic.get(profiles.OBJECT_POSE), s[profiles.OBJECT_POSE], skipped)
    color = topic[profiles.COLOR]
    it, rgb = streams.image_stack(bag_dir, color, s[profiles.COLOR], _color_decoder(sources[profiles.COLOR]),
                                  skipped)
    depth = None
    if s[profiles.DEPTH]:
        dt, depth = streams.image_stack(bag_dir, topic[profiles.DEPTH], s[profiles.DEPTH], messages.decode_depth,
                                        skipped)
        if len(dt) != len(it) or not np.array_equal(dt, it) or depth.shape[1:] != rgb.shape[1:3]:
            common, ic, idp = np.intersect1d(it, dt, return_indices=True)  # keep the frames both have
            if len(common) and depth.shape[1:] == rgb.shape[1:3]:
                it, rgb, depth = common, rgb[ic], depth[idp]
            else:
                skipped[topic[profiles.DEPTH]] = len(dt)
                depth = None
    try:
        metadata = json.loads(custom.get(layout.KEY_EPISODE, '{}'))
        color_frame = s[profiles.COLOR][0].header.frame_id
        camera, extrinsics = camera_model(s[profiles.CAMERA_INFO], s[profiles.TF_STATIC], custom, chosen.base_frame,
                                          chosen.calibration, color_frame)
    except (ValueError, KeyError, TypeError) as err:
        raise CorruptBagError(bag_dir, f'bad custom_data entry or calibration: {err}') from err
    if skipped:
        metadata = {**metadata, KEY_SKIPPED: dict(skipped)} if isinstance(metadata, dict) else metadata
        _log.warning('bag %s: skipped malformed messages %s', bag_dir, skipped)
    log = EpisodeLog(joint_times=jt, q=q, qd=qd, gripper=grip, cmd_times=ct, cmd=cmd,
                     image_times=it, rgb=rgb, depth=depth, camera=camera, metadata=metadata,
                     target_times=tt, targets=targets, object_times=ot, object_poses=objects,
                     provenance={KEY_PROFILE: chosen.name, KEY_EXTRINSICS: extrinsics})
    marker = streams.marker_times(s[profiles.MARKER], log_times[profiles.MARKER]) if s[profiles.MARKER] else None
    return log, marker, chosen


def read_episode(bag_dir, recover: bool = False, profile=None) -> EpisodeLog:
    """Read one bag as one episode.

    Args:
        bag_dir: the rosbag2 directory.
        recover: when metadata.yaml is missing, index the storage file itself (the episode
            metadata and camera extrinsics kept in custom_data are then lost); when an .mcap
            was never closed (writer killed), salvage its complete chunks.
        profile: a BagProfile, a shipped profile's name or a profile YAML path; None picks the
            shipped profile the bag matches (`rev_ros.bags.profiles.match_profile`).

    Returns:
        The EpisodeLog, streams sorted by header stamp (s), joints taken by name. Single
        malformed messages (or ones whose bytes do not decode) are left out with a logged
        warning and counted in metadata['skipped_messages'] ({topic: count});
        metadata['bag_profile'] names the profile and metadata['extrinsics'] where the camera
        pose came from ('' when nowhere).

    Raises:
        CorruptBagError: missing/garbled metadata or storage file, truncated storage.
        MissingTopicError: the bag matches no profile (the line names what it lacks), or a
            required stream has no messages.
        WrongRobotError: the joint states lack the PiPER's joints.
        BadMessageError: every message of a stream is malformed (inconsistent arrays,
            unsupported image encodings).
    """
    return read_session(bag_dir, recover, profile)[0]


def read_episodes(bag_dir, recover: bool = False, profile=None, rule: SplitRule | None = None,
                  report=None) -> list:
    """The episodes of one bag: the whole bag, or the pieces `rule` cuts a session bag into.

    Args:
        bag_dir, recover, profile: as `read_episode`.
        rule: how to split (None: at the profile's episode markers when the bag has them).
        report: callable receiving one line saying what was cut where (nothing when unsplit).

    Returns:
        list of EpisodeLog; each piece of a split bag has provenance['segment'] [t0, t1] s.
    """
    rule = rule or SplitRule()
    log, marker, _profile = read_session(bag_dir, recover, profile, rule.marker_topic)
    pieces, how = split_log(log, marker, rule)
    if how and report is not None:
        spans = ', '.join(f'{p.provenance["segment"][0]:.1f}-{p.provenance["segment"][1]:.1f} s' for p in pieces)
        report(f'bag {bag_dir}: split by {how} into {len(pieces)} episode(s): {spans or "none long enough"}')
    return pieces


def load_episodes(directory, skip_bad: bool = True, recover: bool = False, profile=None,
                  rule: SplitRule | None = None, report=None) -> tuple:
    """Load every bag at or below `directory`, in sorted path order, split into episodes.

    Args:
        directory: a folder of bag directories (or one bag directory).
        skip_bad: collect the errors of unusable bags and go on; False raises the first.
        recover, profile, rule, report: passed to `read_episodes`.

    Returns:
        (episodes: list[EpisodeLog], errors: list[BagError]).
    """
    episodes, errors = [], []
    for bag in find_bags(directory):
        try:
            episodes.extend(read_episodes(bag, recover=recover, profile=profile, rule=rule, report=report))
        except BagError as err:
            if not skip_bad:
                raise
            errors.append(err)
    return episodes, errors
