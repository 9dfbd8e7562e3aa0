"""policy_node's parameters (PolicyNodeConfig, mirrored by config/nodes/policy_node.yaml) and
the checks on referring points that depend on them (workspace box, reach, known frames)."""
from dataclasses import dataclass, field

import numpy as np

from rev_msgs_py import topics
from rev_msgs_py.geometry import transform_matrix
from rev_ros.arm import robot
from rev_ros.paths import checkpoint_path


@dataclass
class PolicyNodeConfig:
    """ROS parameters of policy_node.

    Args:
        checkpoint: checkpoint directory (safetensors + config.json); default: the bundled one.
        device: torch device for inference.
        ddim_steps: denoising steps at inference (0 = the checkpoint's default).
        tpp_every: re-run temporal-position prediction every n anchor steps (0 = once per point).
        interpolator: 'ldh' (the local diffusion head) or a baseline: linear, cubic, min_snap.
        control_rate_hz: rate of the streamed fine targets (the paper streams at 30 Hz).
        lookahead: plan the next segment when this many targets of the current one remain.
        camera_timeout_s: no image for this long holds the arm until images return.
        step_budget_ms: a planning step slower than this is reported with a warning.
        auto_start: start an episode as soon as camera and joint states arrive.
        base_frame: frame of every Cartesian quantity.
        extra_frames: frames accepted for referring points besides base_frame.
        extra_frame_poses: for each extra frame, base_T_frame as x y z qx qy qz qw (flat list).
        workspace_min: lower corner (m) of the box referring points must lie in (base_frame).
        workspace_max: upper corner (m) of that box.
        max_reach_m: referring points farther than this from the shoulder are rejected.
        image_topic, joint_states_topic, referring_point_topic, target_pose_topic,
        gripper_topic, anchors_topic, markers_topic, status_topic: topic names.
    """

    checkpoint: str = ''
    device: str = 'cpu'
    ddim_steps: int = 0
    tpp_every: int = 0
    interpolator: str = 'ldh'
    control_rate_hz: float = 30.0
    lookahead: int = 3
    camera_timeout_s: float = 0.5
    step_budget_ms: float = 100.0
    auto_start: bool = True
    base_frame: str = robot.BASE_FRAME
    extra_frames: list = field(default_factory=lambda: ['world'])
    extra_frame_poses: list = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    workspace_min: list = field(default_factory=lambda: [-0.1, -0.45, 0.02])
    workspace_max: list = field(default_factory=lambda: [0.6, 0.45, 0.6])
    max_reach_m: float = 0.62
    image_topic: str = topics.COLOR_IMAGE
    joint_states_topic: str = topics.JOINT_STATES
    referring_point_topic: str = topics.REFERRING_POINT
    target_pose_topic: str = topics.TARGET_POSE
    gripper_topic: str = topics.GRIPPER_CMD
    anchors_topic: str = topics.ANCHORS
    markers_topic: str = topics.MARKERS
    status_topic: str = topics.POLICY_STATUS


SHOULDER = np.array([0.0, 0.0, 0.123])  # joint2 axis height above base_link (m)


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
    return frames
