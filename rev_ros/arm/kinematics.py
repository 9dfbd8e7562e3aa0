"""PiPER kinematics on Pinocchio: a 6-DoF arm model with the fingers locked.

All poses are in `base_link`; positions in m, quaternions (x, y, z, w).
"""
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rev_ros.arm import robot


@dataclass
class Pose:
    """A rigid pose: position (3,) in m and rotation matrix (3, 3)."""

    position: np.ndarray
    rotation: np.ndarray

    @property
    def quaternion_xyzw(self) -> np.ndarray:
        """Rotation as a unit quaternion (4,), x y z w, w >= 0."""
        q = pin.Quaternion(self.rotation).coeffs().copy()  # pinocchio stores x y z w
        return q if q[3] >= 0 else -q

    def as_vector(self) -> np.ndarray:
        """(7,) position then quaternion xyzw."""
        return np.concatenate([self.position, self.quaternion_xyzw])


def quat_to_matrix(quat_xyzw) -> np.ndarray:
    """Unit quaternion (4,) x y z w -> rotation matrix (3, 3)."""
    x, y, z, w = np.asarray(quat_xyzw, dtype=float) / np.linalg.norm(quat_xyzw)
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


class PiperKinematics:
    """Forward kinematics and Jacobians of the PiPER arm (6 joints, fingers locked open).

    Args:
        urdf: path of the robot description; defaults to config/robots/piper.urdf.
    """

    def __init__(self, urdf=None):
        full = pin.buildModelFromUrdf(str(urdf or robot.urdf_path()))
        lock = [full.getJointId(name) for name in robot.FINGER_JOINTS]
        self.model = pin.buildReducedModel(full, lock, pin.neutral(full))
        self.data = self.model.createData()
        self.tcp_id = self.model.getFrameId(robot.TCP_FRAME)
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()
        self.max_velocity = self.model.velocityLimit.copy()
        names = [self.model.names[i] for i in range(1, self.model.njoints)]
        if names != list(robot.ARM_JOINTS):
            raise ValueError(f'unexpected joint order in {urdf}: {names}')

    @property
    def nq(self) -> int:
        """Number of arm joints (6)."""
        return self.model.nq

    def frame_pose(self, q, frame: str) -> Pose:
        """Pose of `frame` in base_link for joint positions q (6,) rad."""
        fid = self.model.getFrameId(frame)
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        oMf = self.data.oMf[fid]
        return Pose(oMf.translation.copy(), oMf.rotation.copy())

    def fk(self, q) -> Pose:
        """Pose of the tcp in base_link for joint positions q (6,) rad."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        oMf = self.data.oMf[self.tcp_id]
        return Pose(oMf.translation.copy(), oMf.rotation.copy())

    def fk_se3(self, q) -> pin.SE3:
        """tcp pose as a pinocchio SE3 (for IK code)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self.tcp_id].copy()

    def jacobian(self, q, frame: str = robot.TCP_FRAME,
                 reference=pin.ReferenceFrame.LOCAL_WORLD_ALIGNED) -> np.ndarray:
        """Frame Jacobian (6, 6): rows vx vy vz wx wy wz (m/s, rad/s per rad/s), columns joints."""
        fid = self.model.getFrameId(frame)
        q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameJacobian(self.model, self.data, fid, reference)

    def within_limits(self, q, tol: float = 1e-9) -> bool:
        """True when every joint of q (6,) lies inside its position limits."""
        q = np.asarray(q)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))
