"""Bag profiles: which topic and message type carries each stream of a recorded episode.

A profile is a YAML file under `config/bags/` (or any path). Each stream lists candidate topics
in order of preference; the first one the bag holds with the listed type is used:

    name: piper_ros_realsense
    joint_names: vendor            # rev (joint1..6 + gripper), vendor (joint0..5 + joint6 = gripper), auto
    streams:
      joint_states: [{topic: /joint_states_single, type: sensor_msgs/msg/JointState}]
      color: [{topic: /camera/camera/color/image_raw/compressed, type: sensor_msgs/msg/CompressedImage}]
      ...
    calibration: null              # YAML with base_T_camera, used when /tf_static has no chain

`match_profile` picks, for a bag's {topic: type}, the profile that covers its required streams
and the most optional ones (ties go to the first in `builtin_profiles()` order).
"""
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from rev_msgs_py import topics
from rev_ros.bags import layout

JOINT_STATES, JOINT_COMMANDS, COLOR, DEPTH = 'joint_states', 'joint_commands', 'color', 'depth'
CAMERA_INFO, TF_STATIC, TARGETS, OBJECT_POSE, MARKER = 'camera_info', 'tf_static', 'targets', 'object_pose', 'marker'
STREAMS = (JOINT_STATES, JOINT_COMMANDS, COLOR, DEPTH, CAMERA_INFO, TF_STATIC, TARGETS, OBJECT_POSE, MARKER)
REQUIRED = (JOINT_STATES, COLOR)
JOINT_NAMINGS = ('rev', 'vendor', 'auto')
COMPRESSED_IMAGE_TYPE = 'sensor_msgs/msg/CompressedImage'
# The message types each stream may have.
STREAM_TYPES = {
    JOINT_STATES: (layout.JOINT_STATE_TYPE,), JOINT_COMMANDS: (layout.JOINT_STATE_TYPE,),
    COLOR: (layout.IMAGE_TYPE, COMPRESSED_IMAGE_TYPE), DEPTH: (layout.IMAGE_TYPE,),
    CAMERA_INFO: (layout.CAMERA_INFO_TYPE,), TF_STATIC: (layout.TF_TYPE,),
    TARGETS: (layout.POSE_TYPE,), OBJECT_POSE: (layout.POSE_TYPE,),
    MARKER: ('std_msgs/msg/Bool', 'std_msgs/msg/Empty'),
}
BUILTIN = ('rev', 'piper_ros_realsense', 'agx_arm_ros')


@dataclass(frozen=True)
class Source:
    """One candidate topic of a stream."""

    topic: str
    type: str


@dataclass
class BagProfile:
    """Topic map of one recording set-up.

    Args:
        name: profile name (the YAML file's stem for the shipped ones).
        streams: stream -> candidate sources, in order of preference.
        joint_names: how joint_states names the joints: 'rev', 'vendor' or 'auto'.
        base_frame: the frame the extrinsics and labels are expressed in.
        calibration: path of a YAML with `base_T_camera` (4x4) and `frame_id`, or None.
        description: one line for `rev bags inspect`.
        path: where the profile was loaded from.
    """

    name: str
    streams: dict = field(default_factory=dict)
    joint_names: str = 'auto'
    base_frame: str = topics.BASE_FRAME
    calibration: str | None = None
    description: str = ''
    path: str = ''

    def __post_init__(self):
        if self.joint_names not in JOINT_NAMINGS:
            raise ValueError(f'profile {self.name}: joint_names must be one of {JOINT_NAMINGS}, '
                             f'got {self.joint_names!r}')
        for stream, sources in self.streams.items():
            if stream not in STREAMS:
                raise ValueError(f'profile {self.name}: unknown stream {stream!r}; known {list(STREAMS)}')
            for s in sources:
                if s.type not in STREAM_TYPES[stream]:
                    raise ValueError(f'profile {self.name}: {stream} topic {s.topic} has type {s.type}, '
                                     f'expected one of {STREAM_TYPES[stream]}')

    def resolve(self, bag_topics: dict) -> dict:
        """stream -> the Source this bag carries it on (streams the bag lacks are left out).

        Args:
            bag_topics: {topic: message type} of the bag.
        """
        found = {}
        for stream, sources in self.streams.items():
            hit = next((s for s in sources if bag_topics.get(s.topic) == s.type), None)
            if hit is not None:
                found[stream] = hit
        return found

    def missing(self, bag_topics: dict) -> list:
        """Required streams this bag lacks, each as 'stream (topic a | topic b)'."""
        have = self.resolve(bag_topics)
        return [f'{s} ({" | ".join(x.topic for x in self.streams.get(s, ())) or "no topic listed"})'
                for s in REQUIRED if s not in have]

    def with_marker(self, topic: str) -> 'BagProfile':
        """A copy whose episode-marker stream is `topic` (std_msgs Bool or Empty)."""
        streams = dict(self.streams)
        streams[MARKER] = [Source(topic, t) for t in STREAM_TYPES[MARKER]]
        return BagProfile(self.name, streams, self.joint_names, self.base_frame, self.calibration,
                          self.description, self.path)


def profile_from_dict(data: dict, name: str = '', path: str = '') -> BagProfile:
    """A BagProfile from parsed YAML; ValueError naming what is wrong."""
    if not isinstance(data, dict):
        raise ValueError(f'bag profile {path or name} is not a mapping')
    streams = {}
    for stream, sources in (data.get('streams') or {}).items():
        if isinstance(sources, dict):
            sources = [sources]
        try:
            streams[stream] = [Source(str(s['topic']), str(s['type'])) for s in sources or []]
        except (KeyError, TypeError) as err:
            raise ValueError(f'bag profile {path or name}: stream {stream} needs a list of '
                             f'{{topic, type}} entries ({err})') from err
    calibration = data.get('calibration')
    if calibration and path and not Path(calibration).is_absolute():
        calibration = str((Path(path).parent / calibration).resolve())
    return BagProfile(name=str(data.get('name') or name), streams=streams,
                      joint_names=str(data.get('joint_names', 'auto')),
                      base_frame=str(data.get('base_frame', topics.BASE_FRAME)), calibration=calibration,
                      description=str(data.get('description', '')), path=str(path))


def load_profile(name_or_path) -> BagProfile:
    """A shipped profile by name ('rev', 'piper_ros_realsense', 'agx_arm_ros') or a YAML path."""
    from rev_ros.paths import config_path
    path = Path(name_or_path)
    if not path.suffix and not path.exists():
        path = config_path('bags', f'{name_or_path}.yaml')
        if not path.is_file():
            raise ValueError(f'unknown bag profile {name_or_path!r}; shipped: {", ".join(BUILTIN)}, '
                             f'or give the path of a profile YAML')
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ValueError(f'cannot read bag profile {path}: {err}') from err
    return profile_from_dict(data, path.stem, str(path))


def builtin_profiles() -> list:
    """The shipped profiles, in the order ties are broken."""
    return [load_profile(n) for n in BUILTIN]


def match_profile(bag_topics: dict, profiles=None) -> tuple:
    """(best profile or None, {profile name: missing required streams}) for a bag.

    Args:
        bag_topics: {topic: message type} of the bag.
        profiles: candidates (default: the shipped ones).
    """
    profiles = builtin_profiles() if profiles is None else list(profiles)
    best, best_score, missing = None, -1, {}
    for p in profiles:
        lacks = p.missing(bag_topics)
        missing[p.name] = lacks
        score = len(p.resolve(bag_topics))
        if not lacks and score > best_score:
            best, best_score = p, score
    return best, missing


def no_match_line(bag_topics: dict, missing: dict) -> str:
    """One line for a bag no profile matches: what the closest profile lacks."""
    closest = min(missing, key=lambda n: len(missing[n])) if missing else None
    held = ', '.join(sorted(bag_topics)) or 'no topics'
    if closest is None:
        return f'no bag profile to match (topics: {held})'
    return (f'matches no bag profile; closest {closest!r} lacks {"; ".join(missing[closest])} '
            f'(bag topics: {held}); pass --bag-profile NAME|FILE')
