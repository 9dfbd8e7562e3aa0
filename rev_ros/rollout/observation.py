"""LiveObservation: what policy_node hands its planner (picklable without ROS or torch)."""
from dataclasses import dataclass

import numpy as np


@dataclass
class LiveObservation:
    """What the controller sees: latest camera frame and robot state (tcp pose may be the
    pose the arm will be at when a new plan is spliced in).

    Args:
        rgb: (H, W, 3) uint8 camera image.
        tcp_pose: (7,) x y z qx qy qz qw in base_link, m.
        gripper_m: gripper opening, m.
        q6: (6,) measured arm joints, rad (None: unknown).
        depth: (H, W) m, for encoder.type: points (nodes/depth_input.py).
        camera: its CameraModel (intrinsics + base_T_camera).
        time_s: when the chunk planned from it starts streaming (monotonic s).
    """

    rgb: np.ndarray
    tcp_pose: np.ndarray
    gripper_m: float
    q6: np.ndarray | None = None
    depth: np.ndarray | None = None
    camera: object | None = None
    time_s: float | None = None
