"""Fixed pinhole RGB-D camera rendered with PyBullet's TinyRenderer (no GUI, no GPU).

Optical frame convention: x right, y down, z forward. Depth is metric z along the optical axis,
recovered from the OpenGL z-buffer, so deproject(u, v, depth) inverts the projection exactly.
"""
import numpy as np
import pybullet as p


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


class Camera:
    """Intrinsics, extrinsics and rendering of one fixed camera.

    Args:
        config: CameraConfig (size, fov, eye/target/up, clipping planes).
    """

    def __init__(self, config):
        self.config = config
        self.width, self.height = int(config.width), int(config.height)
        self.k = self._intrinsics()
        self.base_T_camera = self._extrinsics()
        self._view = p.computeViewMatrix(config.eye, config.target, config.up)
        self._proj = p.computeProjectionMatrixFOV(
            config.fov_deg, self.width / self.height, config.near, config.far)

    def _intrinsics(self) -> np.ndarray:
        fy = 0.5 * self.height / np.tan(0.5 * np.deg2rad(self.config.fov_deg))
        return np.array([[fy, 0.0, 0.5 * (self.width - 1)],
                         [0.0, fy, 0.5 * (self.height - 1)],
                         [0.0, 0.0, 1.0]])

    def _extrinsics(self) -> np.ndarray:
        forward = _unit(np.subtract(self.config.target, self.config.eye))
        right = _unit(np.cross(forward, self.config.up))
        down = np.cross(forward, right)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([right, down, forward])
        T[:3, 3] = self.config.eye
        return T

    def render(self, client: int):
        """Render the scene of PyBullet `client`.

        Returns:
            rgb (H, W, 3) uint8 and depth (H, W) float32 in m (z along the optical axis).
        """
        _, _, rgba, zbuf, _ = p.getCameraImage(
            self.width, self.height, self._view, self._proj, renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK, shadow=0, physicsClientId=client)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[..., :3]
        z = np.asarray(zbuf, dtype=np.float64).reshape(self.height, self.width)
        near, far = self.config.near, self.config.far
        depth = far * near / (far - (far - near) * z)
        return np.ascontiguousarray(rgb), depth.astype(np.float32)

    def deproject(self, u, v, depth) -> np.ndarray:
        """Pixel (u column, v row, px) at `depth` m -> (3,) point in base_link (arrays broadcast)."""
        u, v, depth = (np.asarray(a, dtype=float) for a in (u, v, depth))
        x = (u - self.k[0, 2]) / self.k[0, 0] * depth
        y = (v - self.k[1, 2]) / self.k[1, 1] * depth
        pc = np.stack([x, y, depth], axis=-1)
        return pc @ self.base_T_camera[:3, :3].T + self.base_T_camera[:3, 3]

    def project(self, point) -> np.ndarray:
        """(…, 3) points in base_link -> (…, 3) of (u, v, depth) in px, px, m."""
        T = np.linalg.inv(self.base_T_camera)
        pc = np.asarray(point, dtype=float) @ T[:3, :3].T + T[:3, 3]
        uv = pc @ self.k.T
        return np.concatenate([uv[..., :2] / uv[..., 2:3], pc[..., 2:3]], axis=-1)
