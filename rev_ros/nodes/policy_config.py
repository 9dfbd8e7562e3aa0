"""policy_node's parameters (PolicyNodeConfig; config/nodes/policy_node.yaml is generated from it
by `rev config dump`) and the checks on referring points that depend on them (workspace box, reach,
known frames)."""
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
        checkpoint: checkpoint directory (safetensors weights + config.json); '' = the bundled
            share/rev_ros/checkpoints/pick_place. Read at start-up.
        device: torch device of the planner, e.g. 'cpu' or 'cuda:0'. Read at start-up.
        ddim_steps: denoising steps per plan, 0 to 1000; 0 = the checkpoint's own.
        tpp_every: re-run the temporal-position prediction every n anchor steps, 0 to 1000; 0 = once
            per referring point.
        gripper_guard: [before, after] anchors (each 0 to 100) around a planned gripper change where no
            referring anchor is placed; [] = the checkpoint's own, [0, 0] = the paper's TPP.
        interpolator: how the anchors become fine targets: 'ldh' (the local diffusion head), or a
            baseline 'linear', 'cubic', 'min_snap'.
        method: 'rev', or a baseline of rev_core.methods: 'none', 'guided', or 'dp_concat' with a checkpoint
            of that kind (e.g. checkpoints/pick_place_dp_concat). Read at start-up.
        planner: where the policy plans: 'process' (a child process, sharing no interpreter lock with
            the target stream) or 'thread' (a worker thread of this process). Read at start-up.
        stream: who publishes the targets: 'process' (a child process, node `<name>_stream`) or
            'thread' (a thread of this process). Read at start-up.
        control_rate_hz: rate of the streamed fine targets, Hz (1 to 1000; the paper streams at 30).
        stream_priority: SCHED_FIFO priority of the thread that publishes the targets, 0 to 99 (0 = the
            normal scheduler); refused without root or an rtprio limit (a warning, then the normal
            scheduler). Read at start-up.
        planner_priority: SCHED_FIFO priority of the planning thread with `planner:=process`, 0 to 99
            (0 = the normal scheduler) and below stream_priority: faster reactions, later targets at
            subscribers on the normal scheduler. Refused: a warning. Read at start-up.
        planner_priority_scope: when planner_priority and planner_nice hold: 'reaction' (for a plan
            with new points, until its anchors are out) or 'all' (for every plan). Read at start-up.
        planner_nice: CFS nice (-20 to 0) of the planning thread and of its process's task group, in
            planner_priority_scope; 0 = left alone. Refused without root or an RLIMIT_NICE: a warning.
            Read at start-up.
        lookahead: targets still queued when the next segment is planned, 0 to 100 (3 = 100 ms at
            30 Hz); more rides out slower planning steps but plans from an older image.
        adaptive_lookahead: plan earlier when planning is slow: once the queue holds no more than the
            targets of 1.5x the slowest of the last 10 planning steps, plus two (never below lookahead).
        camera_timeout_s: no image for this long holds the arm until images return, s (0.01 to 60).
        step_budget_ms: expected planning time, ms (1 to 10000): the lookahead before the first step;
            a slower step is warned about only when the target stream ran dry waiting for it.
        auto_start: start an episode as soon as camera and joint states arrive; false waits in
            'ready' for rev/reset or a referring point.
        joint_state_timeout_s: joint states older than this hold the arm, s (0.01 to 60).
        arm_jump_m: a measured tcp jump larger than this (a reset, a restart) restarts the episode
            from the measured pose, m (0.001 to 10).
        camera_width: accept only images this wide, px (0 to 100000); 0 = any size, each frame
            centre-cropped and resized to the model input (rev_core.frame_fit).
        camera_height: accept only images this high, px (0 to 100000); 0 = any size.
        image_transport: 'raw' (sensor_msgs/Image on image_topic) or 'compressed'
            (sensor_msgs/CompressedImage, jpeg or png, on `<image_topic>/compressed`). Read at start-up.
        retarget_m: a point list whose points each moved by at most this keeps its slots (a moving
            point), m (0 to 1); a larger move makes a new list.
        max_path_points: most poses of a referring_path, 1 to 1000; a longer path is rejected, unread
            when its serialised size already says so.
        min_replan_interval_s: at most one re-plan for new points per this interval, s (0 to 10);
            bursts are coalesced, the latest list wins.
        time_scale_referring: slow the segments at a referring anchor down to referring_max_speed_mps
            and the joint limits, so that the arm, not only the plan, passes the point.
        referring_max_speed_mps: tcp speed limit on the segments at a referring anchor, m/s (0.01 to 2).
        referring_dwell: targets holding a referring anchor once it is reached, 0 to 100.
        referring_max_stretch: longest a time-scaled segment may last, in multiples of its planned
            duration (1 to 1000).
        reach_tolerance_m: the last target of a referring anchor's dwell is streamed again while the
            measured tcp is farther than this from it, m (0.0005 to 0.5).
        reach_max_hold_s: longest wait for the arm at a referring anchor, s (0 to 10); 0 = no wait.
        lead_moving_points: aim a moving point (one re-targeted by small moves) at where its velocity
            over the last 0.5 s says it will be when the arm reaches its anchor.
        point_lead_s: lead beyond the planned time to the anchor (the servo's lag), s (0 to 5).
        follow_moving_points: shift the targets around a moving point's anchor, as they are streamed,
            to where the point is then (rev_ros.rollout.point_follow).
        follow_max_offset_m: cap of that shift, m (0 to 1).
        target_liveliness_s: DDS liveliness lease offered on liveliness_topic by a publisher that never
            publishes, s (0 to 10); ik_node brakes as soon as it lapses. 0 = no such publisher.
        liveliness_topic: the liveliness topic (std_msgs/Empty, never published).
        base_frame: frame of every Cartesian quantity (targets, anchors, workspace box).
        frame_aliases: frames declared equal to base_frame, e.g. [map, world] for RViz's fixed frame.
        extra_frames: frames accepted for referring points besides base_frame and its aliases.
        extra_frame_poses: base_T_frame of each extra frame as x y z (m) qx qy qz qw, 7 values per
            frame in one flat list.
        workspace_min: lower corner x y z of the box referring points must lie in, m in base_frame.
        workspace_max: upper corner x y z of that box, m, above workspace_min on every axis.
        max_reach_m: referring points farther than this from the shoulder are rejected, m (0.05 to 2).
        image_topic: colour image input (sensor_msgs/Image, or CompressedImage on
            `<image_topic>/compressed`).
        joint_states_topic: measured joints input (sensor_msgs/JointState, joint1..joint6 + gripper).
        referring_point_topic: one referring point (geometry_msgs/PointStamped); replaces the list.
        referring_path_topic: several referring points in order (nav_msgs/Path); replaces the list.
        ik_status_topic: ik_node's status (diagnostic_msgs/DiagnosticStatus); its publisher vanishing
            holds the arm.
        target_pose_topic: tcp target output (geometry_msgs/PoseStamped in base_frame).
        gripper_topic: gripper opening output (std_msgs/Float64, m, 0 closed to 0.08 open).
        anchors_topic: the current anchor plan (nav_msgs/Path, latched).
        markers_topic: RViz markers of the points, anchors and executed path
            (visualization_msgs/MarkerArray).
        status_topic: the node's status (diagnostic_msgs/DiagnosticStatus).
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
    referring_path_topic: str = topics.REFERRING_PATH
    ik_status_topic: str = topics.IK_STATUS
    target_pose_topic: str = topics.TARGET_POSE
    gripper_topic: str = topics.GRIPPER_CMD
    anchors_topic: str = topics.ANCHORS
    markers_topic: str = topics.MARKERS
    status_topic: str = topics.POLICY_STATUS


SHOULDER = np.array([0.0, 0.0, 0.123])  # joint2 axis height above base_link (m)

# Parameters that can change while the node runs (`ros2 param set`); every other one is
# read-only (topics, rates, checkpoint, device: a change needs a restart).
LIVE = ('ddim_steps', 'tpp_every', 'adaptive_lookahead', 'gripper_guard', 'interpolator', 'camera_timeout_s',
        'step_budget_ms', 'joint_state_timeout_s', 'arm_jump_m', 'retarget_m', 'max_path_points',
        'min_replan_interval_s', 'time_scale_referring', 'referring_max_speed_mps', 'referring_dwell',
        'referring_max_stretch', 'reach_tolerance_m', 'reach_max_hold_s', 'lead_moving_points', 'point_lead_s',
        'follow_moving_points', 'follow_max_offset_m', 'frame_aliases', 'extra_frames', 'extra_frame_poses',
        'workspace_min', 'workspace_max', 'max_reach_m')
RANGES = {'ddim_steps': (0, 1000), 'tpp_every': (0, 1000), 'control_rate_hz': (1.0, 1000.0),
          'stream_priority': (0, 99), 'planner_priority': (0, 99), 'planner_nice': (-20, 0), 'lookahead': (0, 100),
          'camera_timeout_s': (0.01, 60.0), 'step_budget_ms': (1.0, 10000.0), 'joint_state_timeout_s': (0.01, 60.0),
          'arm_jump_m': (0.001, 10.0), 'retarget_m': (0.0, 1.0), 'min_replan_interval_s': (0.0, 10.0),
          'referring_max_speed_mps': (0.01, 2.0), 'referring_dwell': (0, 100), 'referring_max_stretch': (1.0, 1000.0),
          'reach_tolerance_m': (0.0005, 0.5), 'reach_max_hold_s': (0.0, 10.0), 'point_lead_s': (0.0, 5.0),
          'follow_max_offset_m': (0.0, 1.0), 'target_liveliness_s': (0.0, 10.0), 'max_reach_m': (0.05, 2.0),
          'camera_width': (0, 100000), 'camera_height': (0, 100000), 'max_path_points': (1, 1000)}
INTERPOLATOR_NAMES = ('ldh', 'linear', 'cubic', 'min_snap')
PLANNER_KINDS = ('process', 'thread')
PRIORITY_SCOPES = ('all', 'reaction')


def gripper_guard_of(cfg: 'PolicyNodeConfig'):
    """The RevPolicy gripper_guard of the parameter: 'checkpoint' for [], (before, after), None for [0, 0]."""
    if not len(cfg.gripper_guard):
        return 'checkpoint'
    guard = tuple(int(v) for v in cfg.gripper_guard)
    return guard if any(guard) else None


def controller_config(cfg: 'PolicyNodeConfig'):
    """The PolicyController settings (rev_ros.rollout.policy_controller.ControllerConfig) of the parameters."""
    from rev_ros.rollout.policy_controller import ControllerConfig
    from rev_ros.rollout.reach_hold import ReachHold
    return ControllerConfig(control_dt=1.0 / cfg.control_rate_hz, time_scale_referring=cfg.time_scale_referring,
                            referring_max_speed_mps=cfg.referring_max_speed_mps, referring_dwell=cfg.referring_dwell,
                            referring_max_stretch=cfg.referring_max_stretch, lead_moving_points=cfg.lead_moving_points,
                            point_lead_s=cfg.point_lead_s, follow_moving_points=cfg.follow_moving_points,
                            follow_max_offset_m=cfg.follow_max_offset_m,
                            reach=ReachHold(cfg.reach_tolerance_m, cfg.reach_max_hold_s))


def policy_spec(cfg: 'PolicyNodeConfig'):
    """How the planner builds the policy (rev_ros.rollout.policy_loading.PolicySpec) from the parameters."""
    from rev_ros.rollout.policy_loading import PolicySpec
    return PolicySpec(cfg.checkpoint or default_checkpoint(), method=cfg.method, device=cfg.device,
                      ddim_steps=cfg.ddim_steps or None, tpp_every=cfg.tpp_every or None, interpolator=cfg.interpolator,
                      gripper_guard=gripper_guard_of(cfg), retarget_m=cfg.retarget_m, controller=controller_config(cfg),
                      priority=cfg.planner_priority, priority_scope=cfg.planner_priority_scope, nice=cfg.planner_nice)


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
