"""EpisodeLog: the time series of one episode, as the live topics carry them.

Produced by the in-process rollout (simulation) and by the recorder node (live topics);
written to and read from rosbag2 by `rev_ros.bags`. Units: s, rad, rad/s, m.
"""
from dataclasses import dataclass, field

import numpy as np

from rev_msgs_py import topics


@dataclass
class CameraModel:
    """Pinhole camera: intrinsics and the camera pose in base_link.

    Args:
        width: image width in px.
        height: image height in px.
        k: (3, 3) intrinsic matrix (fx, fy, cx, cy in px), optical frame (z forward, x right, y down).
        base_T_camera: (4, 4) pose of the camera optical frame in base_link.
        frame_id: optical frame name used in message headers.
    """

    width: int
    height: int
    k: np.ndarray
    base_T_camera: np.ndarray
    frame_id: str = topics.CAMERA_OPTICAL_FRAME


@dataclass
class EpisodeLog:
    """One episode's recorded streams.

    Args:
        joint_times: (T,) s, stamps of the joint state samples.
        q: (T, 6) rad, measured arm joints joint1..joint6.
        qd: (T, 6) rad/s, measured joint velocities.
        gripper: (T,) m, measured gripper opening.
        cmd_times: (C,) s, stamps of the joint commands.
        cmd: (C, 7) commanded joint1..joint6 (rad) and gripper opening (m), as on joint_ctrl_single.
        image_times: (K,) s, stamps of the camera frames.
        rgb: (K, H, W, 3) uint8 colour frames.
        depth: (K, H, W) float32 depth in m, or None when not recorded.
        camera: the camera model, or None.
        metadata: free-form episode facts (task, seed, success, referring_point...).
        target_times: (S,) s, stamps of the commanded tcp targets, or None when not recorded.
        targets: (S, 7) commanded tcp targets x y z qx qy qz qw in base_link (what the
            controller streamed on target_pose: the action a demonstration teaches), or None.
        object_times: (O,) s, stamps of the simulator's object poses, or None (simulation only).
        object_poses: (O, 7) object pose x y z qx qy qz qw in base_link, or None; with
            metadata['goal_position'] the privileged state of the DIAGNOSTIC state encoder.
        provenance: how a bag reader got the episode ('bag_profile', 'extrinsics' source,
            'segment' [t0, t1] s of a split session bag); empty for a live roll-out.
    """

    joint_times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    gripper: np.ndarray
    cmd_times: np.ndarray
    cmd: np.ndarray
    image_times: np.ndarray
    rgb: np.ndarray
    depth: np.ndarray | None = None
    camera: CameraModel | None = None
    metadata: dict = field(default_factory=dict)
    target_times: np.ndarray | None = None
    targets: np.ndarray | None = None
    object_times: np.ndarray | None = None
    object_poses: np.ndarray | None = None
    provenance: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Seconds from the first to the last joint sample."""
        return float(self.joint_times[-1] - self.joint_times[0]) if len(self.joint_times) else 0.0
