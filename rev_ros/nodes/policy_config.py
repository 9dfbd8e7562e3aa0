"""policy_node's parameters (PolicyNodeConfig, mirrored by config/nodes/policy_node.yaml) and
the checks on referring points that depend on them (workspace box, reach, known frames)."""
from dataclasses import dataclass, field

import numpy as np

from rev_msgs_py import topics
from rev_msgs_py.geometry import transform_matrix
from rev_ros.arm import robot
from rev_ros.nodes.color_input import TRANSPORTS as IMAGE_TRANSPORTS
from rev_ros.paths import checkpoint_path


@dataclass
class PolicyNodeConfig:
    """ROS parameters of policy_node.

    Args:
        checkpoint: checkpoint directory (safetensors + config.json); default: the bundled one.
        device: torch device for inference.
        ddim_steps: denoising steps at inference (0 = the checkpoint's default).
        tpp_every: re-run temporal-position prediction every n anchor steps (0 = once per point).
        gripper_guard: [before, after] anchors around a planned gripper change where no referring
            anchor is placed (rev_core.policy.RevPolicy.gripper_guard); [] = the checkpoint's
            own (slot_transformer.gripper_guard), [0, 0] = the paper's TPP.
        interpolator: 'ldh' (the local diffusion head) or a baseline: linear, cubic, min_snap.
        method: 'rev' or a baseline of rev_core.methods.load_method (none, guided, dp_concat; the
            checkpoint must be of the matching kind); read at start-up.
        planner: 'process' (the policy plans in a child process, so planning never holds up
            this node's callbacks and its 30 Hz target stream; rev_ros.rollout.planner_process)
            or 'thread' (on a worker thread of this process; they share Python's interpreter
            lock); read at start-up.
        stream: 'process' (the targets are published by a small child process, node
            `<name>_stream`, that shares no interpreter lock with this node:
            rev_ros.nodes.stream_process) or 'thread' (by a thread of this process); read at
            start-up.
        control_rate_hz: rate of the streamed fine targets (the paper streams at 30 Hz).
        stream_priority: SCHED_FIFO priority (1-99) of the thread that publishes the targets
            (in the stream process, or in this one with `stream:=thread`), so that it wakes on
            time on a loaded machine (rev_ros.rollout.periodic), as ik_node's command loop
            does; refused without the permission (root or an rtprio limit), then a warning
            and the normal scheduler; 0 = the normal scheduler. Read at start-up.
        planner_priority: SCHED_FIFO priority (1-99) of the planning thread of the planner
            process (`planner:=process` only), set once the policy is loaded, so that a
            re-plan for a new point is not queued behind the simulator and the other nodes on
            a loaded machine; below stream_priority and ik_node's command_priority, so it
            never delays a target or a joint command. Off by default: on the 2-core machine
            20 made reactions faster (publish -> anchors p95 62-68 ms against 77-133 ms,
            2026-12-22), but a subscriber on the normal scheduler then received the targets
            with gaps up to 58.7 ms (41-45 ms without). Refused: a warning and the normal scheduler;
            0 = the normal scheduler. Read at start-up.
        planner_priority_scope: 'reaction' (planner_priority only for a plan with new points,
            from its request until its anchors are out; every other plan, and that plan's local
            head, on the normal scheduler) or 'all' (for every plan). Read at start-up.
        planner_nice: CFS nice (-20..0) of the planner process's planning thread in the same
            scope as planner_priority (with 'reaction': for a plan with new points until its
            anchors are out), and of the planner process's task group where the kernel groups
            tasks by session (autogroup: there a thread's nice counts only inside its group,
            which is why renicing the thread alone changed nothing). A larger CPU share while
            it holds, taking the CPU from no one outright. Refused (no root or RLIMIT_NICE): a
            warning and nice 0; 0 = left alone. Read at start-up.
        lookahead: plan the next segment when this many targets remain queued (may exceed one
            segment: a deeper queue rides out slow planning steps on a loaded machine).
        adaptive_lookahead: plan earlier when planning is slow: the next segment is planned
            when the queue holds no more than the targets streamed during 1.5x the slowest of
            the last 10 planning steps (step_budget_ms before the first), plus two (never
            fewer than `lookahead`); a new point's
            re-plan starts from a target that far ahead, timed by the slowest recent re-plans.
        camera_timeout_s: no image for this long holds the arm until images return.
        step_budget_ms: expected planning time; a step slower than this is warned about only
            when the target stream ran dry while waiting for it.
        auto_start: start an episode as soon as camera and joint states arrive (false: wait
            in 'ready' for rev/reset or a referring point).
        joint_state_timeout_s: joint states older than this (or rev/ik_status gone) hold the arm.
        arm_jump_m: a measured tcp jump larger than this (reset, restart) restarts the episode.
        camera_width: accept only images this wide, px; 0 = any size (the policy centre-crops
            and resizes every frame to its model input, as in training: rev_core.frame_fit).
        camera_height: accept only images this high, px; 0 = any size.
        image_transport: 'raw' (sensor_msgs/Image on image_topic) or 'compressed'
            (sensor_msgs/CompressedImage, jpeg or png, on `<image_topic>/compressed`); read at start-up.
        retarget_m: a point list moved by at most this per point keeps its slots (a moving
            point); a larger move is a new list.
        max_path_points: a referring_path with more poses is rejected, unread when its size
            already says so (deserialising a 5,000-pose path took ~0.2 s here).
        min_replan_interval_s: at most one re-plan for new points in this many s (bursts are
            coalesced, the latest wins).
        time_scale_referring: slow the segments at a referring anchor down to the limits so
            the arm, not only the plan, passes the point.
        referring_max_speed_mps: tcp speed limit on those segments, m/s.
        referring_dwell: targets holding a referring anchor once it is reached.
        referring_max_stretch: a time-scaled segment lasts at most this many times its plan.
        reach_tolerance_m: the last target of a referring anchor's dwell is streamed again
            while the measured tcp is farther than this from it (rev_ros.rollout.reach_hold):
            the stream waits for the arm at the point, m.
        reach_max_hold_s: that wait lasts at most this long (0: never wait), s.
        lead_moving_points: aim a moving point (one re-targeted by small moves) at where it will
            be when the arm reaches its anchor, from its velocity over the last 0.5 s
            (rev_ros.rollout.policy_controller).
        point_lead_s: lead beyond the planned time to the anchor (the servo's lag), s.
        follow_moving_points: the targets around a moving point's anchor are shifted, as they
            are streamed, to where the point is then (rev_ros.rollout.point_follow): the arm
            passes a point that moved otherwise than its lead said (one at slot 1, planned before
            its motion was seen).
        follow_max_offset_m: cap of that shift, m.
        target_liveliness_s: DDS liveliness lease (AUTOMATIC) offered by a publisher on
            liveliness_topic that never publishes, s: ik_node watches it (its
            target_liveliness_s, 0.15 s) and brakes as soon as this node is gone (kill -9, a
            crash) instead of after its stale-target timeout; the middleware asserts it on its
            own thread, so a busy executor does not lose it. 0 = no such publisher.
        liveliness_topic: that topic (std_msgs/Empty).
        base_frame: frame of every Cartesian quantity.
        frame_aliases: frames declared equal to base_frame (e.g. [map, world] for RViz).
        extra_frames: frames accepted for referring points besides base_frame.
        extra_frame_poses: for each extra frame, base_T_frame as x y z qx qy qz qw (flat list).
        workspace_min: lower corner (m) of the box referring points must lie in (base_frame).
        workspace_max: upper corner (m) of that box.
        max_reach_m: referring points farther than this from the shoulder are rejected.
        image_topic, joint_states_topic, referring_point_topic, referring_path_topic: input topics.
        ik_status_topic: rev/ik_status of ik_node (its publisher vanishing holds the arm).
        target_pose_topic, gripper_topic, anchors_topic, markers_topic, status_topic: output topics.
    """

    checkpoint: str = ''
    device: str = 'cpu'
    ddim_steps: int = 0
    tpp_every: int = 0
    gripper_guard: list = field(default_factory=list)
    interpolator: str = 'ldh'
    method: str = 'rev'
    planner: str = 'process'
    stream: str = 'process'
    control_rate_hz: float = 30.0
    stream_priority: int = 50
    planner_priority: int = 0
    planner_priority_scope: str = 'reaction'
    planner_nice: int = 0
    lookahead: int = 3
    adaptive_lookahead: bool = True
    camera_timeout_s: float = 0.5
    step_budget_ms: float = 100.0
    auto_start: bool = False
    joint_state_timeout_s: float = 0.5
    arm_jump_m: float = 0.05
    camera_width: int = 0
    camera_height: int = 0
    image_transport: str = 'raw'
    retarget_m: float = 0.05
    max_path_points: int = 16
    min_replan_interval_s: float = 0.25
    time_scale_referring: bool = True
    referring_max_speed_mps: float = 0.15
    referring_dwell: int = 4
    referring_max_stretch: float = 16.0
    reach_tolerance_m: float = 0.005
    reach_max_hold_s: float = 0.6
    lead_moving_points: bool = True
    point_lead_s: float = 0.1
    follow_moving_points: bool = True
    follow_max_offset_m: float = 0.08
    target_liveliness_s: float = 0.1
    liveliness_topic: str = topics.TARGET_STREAM_ALIVE
    base_frame: str = robot.BASE_FRAME
    frame_aliases: list = field(default_factory=list)
    extra_frames: list = field(default_factory=lambda: ['world'])
    extra_frame_poses: list = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    workspace_min: list = field(default_factory=lambda: [-0.1, -0.45, 0.02])
    workspace_max: list = field(default_factory=lambda: [0.6, 0.45, 0.6])
    max_reach_m: float = 0.62
    image_topic: str = topics.COLOR_IMAGE
    joint_states_topic: str = topics.JOINT_STATES
    referring_point_topic: str = topics.REFERRING_POINT
    referring_path_topic: str = 'referring_path'
    ik_status_topic: str = topics.IK_STATUS
    target_pose_topic: str = topics.TARGET_POSE
    gripper_topic: str = topics.GRIPPER_CMD
    anchors_topic: str = topics.ANCHORS
    markers_topic: str = topics.MARKERS
    status_topic: str = topics.POLICY_STATUS


SHOULDER = np.array([0.0, 0.0, 0.123])  # joint2 axis height above base_link (m)

# Parameters that can change while the node runs (`ros2 param set`); every other one is
# read-only (topics, rates, checkpoint, device: a change needs a restart).
LIVE = ('ddim_steps', 'tpp_every', 'adaptive_lookahead', 'gripper_guard', 'interpolator', 'camera_timeout_s', 'step_budget_ms',
        'joint_state_timeout_s', 'arm_jump_m', 'retarget_m', 'max_path_points', 'min_replan_interval_s',
        'time_scale_referring', 'referring_max_speed_mps', 'referring_dwell', 'referring_max_stretch', 'reach_tolerance_m', 'reach_max_hold_s', 'lead_moving_points',
        'point_lead_s', 'follow_moving_points', 'follow_max_offset_m', 'frame_aliases',
        'extra_frames', 'extra_frame_poses', 'workspace_min', 'workspace_max', 'max_reach_m')
RANGES = {'ddim_steps': (0, 1000), 'tpp_every': (0, 1000), 'control_rate_hz': (1.0, 1000.0), 'stream_priority': (0, 99), 'planner_priority': (0, 99), 'planner_nice': (-20, 0),
          'lookahead': (0, 100), 'camera_timeout_s': (0.01, 60.0), 'step_budget_ms': (1.0, 10000.0),
          'joint_state_timeout_s': (0.01, 60.0), 'arm_jump_m': (0.001, 10.0), 'retarget_m': (0.0, 1.0),
          'min_replan_interval_s': (0.0, 10.0), 'referring_max_speed_mps': (0.01, 2.0),
          'referring_dwell': (0, 100), 'referring_max_stretch': (1.0, 1000.0), 'reach_tolerance_m': (0.0005, 0.5), 'reach_max_hold_s': (0.0, 10.0), 'point_lead_s': (0.0, 5.0), 'follow_max_offset_m': (0.0, 1.0), 'target_liveliness_s': (0.0, 10.0), 'max_reach_m': (0.05, 2.0), 'camera_width': (0, 100000),
          'camera_height': (0, 100000), 'max_path_points': (1, 1000)}
INTERPOLATOR_NAMES = ('ldh', 'linear', 'cubic', 'min_snap')
PLANNER_KINDS = ('process', 'thread')
PRIORITY_SCOPES = ('all', 'reaction')


def gripper_guard_of(cfg: 'PolicyNodeConfig'):
    """The RevPolicy gripper_guard of the parameter: 'checkpoint' for [], (before, after), None for [0, 0]."""
    if not len(cfg.gripper_guard):
        return 'checkpoint'
    guard = tuple(int(v) for v in cfg.gripper_guard)
    return guard if any(guard) else None


def read_only_names(cfg: 'PolicyNodeConfig') -> tuple:
    """Names of the parameters that need a restart to change."""
    return tuple(f for f in vars(cfg) if f not in LIVE)


def check_config(cfg: 'PolicyNodeConfig') -> str:
    """'' when the live parameters of `cfg` are usable, else the reason (refused by ros2 param set)."""
    for name in ('workspace_min', 'workspace_max'):
        box = np.asarray(getattr(cfg, name), dtype=float)
        if box.shape != (3,) or not np.all(np.isfinite(box)):
            return f'{name} needs 3 finite values (x y z, m), got {list(getattr(cfg, name))}'
    if np.any(np.asarray(cfg.workspace_min, float) >= np.asarray(cfg.workspace_max, float)):
        return f'workspace_min {list(cfg.workspace_min)} must be below workspace_max {list(cfg.workspace_max)}'
    if cfg.interpolator not in INTERPOLATOR_NAMES:
        return f'interpolator must be one of {list(INTERPOLATOR_NAMES)}, got {cfg.interpolator!r}'
    from rev_core.methods import METHOD_NAMES
    if cfg.method not in METHOD_NAMES:
        return f'method must be one of {list(METHOD_NAMES)}, got {cfg.method!r}'
    if cfg.planner not in PLANNER_KINDS:
        return f'planner must be one of {list(PLANNER_KINDS)}, got {cfg.planner!r}'
    if cfg.stream not in PLANNER_KINDS:
        return f'stream must be one of {list(PLANNER_KINDS)}, got {cfg.stream!r}'
    if cfg.image_transport not in IMAGE_TRANSPORTS:
        return f'image_transport must be one of {list(IMAGE_TRANSPORTS)}, got {cfg.image_transport!r}'
    if cfg.planner_priority_scope not in PRIORITY_SCOPES:
        return f'planner_priority_scope must be one of {list(PRIORITY_SCOPES)}, got {cfg.planner_priority_scope!r}'
    if cfg.ddim_steps < 0 or cfg.tpp_every < 0:
        return 'ddim_steps and tpp_every must be >= 0'
    guard = list(cfg.gripper_guard)
    if guard and (len(guard) != 2 or not all(isinstance(v, int) and 0 <= v <= 100 for v in guard)):
        return f'gripper_guard must be [], or [before, after] anchors in 0..100 ([0, 0] = off), got {guard}'
    if not all(isinstance(a, str) and a for a in cfg.frame_aliases):
        return f'frame_aliases must be frame names, got {list(cfg.frame_aliases)}'
    try:
        known_frames(cfg)
    except ValueError as err:
        return str(err)
    return ''


def default_checkpoint() -> str:
    """The checkpoint bundled with the package (pick_place)."""
    return str(checkpoint_path('pick_place'))


def check_workspace(point, cfg: PolicyNodeConfig) -> str:
    """'' when `point` (3,) is inside the configured workspace, else the reason it is not."""
    lo, hi = np.asarray(cfg.workspace_min), np.asarray(cfg.workspace_max)
    if np.any(point < lo) or np.any(point > hi):
        return f'point {np.round(point, 3).tolist()} outside workspace box {lo.tolist()}..{hi.tolist()}'
    reach = float(np.linalg.norm(point - SHOULDER))
    if reach > cfg.max_reach_m:
        return f'point {np.round(point, 3).tolist()} is {reach:.2f} m from the shoulder (max {cfg.max_reach_m} m)'
    return ''


def known_frames(cfg: PolicyNodeConfig) -> dict:
    """{frame: base_T_frame (4, 4)} from the extra_frames / extra_frame_poses parameters."""
    poses = np.asarray(cfg.extra_frame_poses, dtype=float).reshape(-1, 7)
    if len(poses) != len(cfg.extra_frames):
        raise ValueError(f'extra_frame_poses has {len(poses)} poses for {len(cfg.extra_frames)} extra_frames')
    frames = {cfg.base_frame: np.eye(4)}
    for name, pose in zip(cfg.extra_frames, poses):
        frames[name] = transform_matrix(pose[:3], pose[3:])
    for alias in cfg.frame_aliases:
        frames[str(alias)] = np.eye(4)
    return frames


def unknown_frame_hint(frame_id: str) -> str:
    """What to set so that points in `frame_id` are accepted."""
    return f"set frame_aliases:=[{frame_id}] if it equals base_link, or extra_frames + extra_frame_poses"
