"""Physics and camera settings of the simulated PiPER (config/sim.yaml is generated from them by
`rev config dump`)."""
from dataclasses import dataclass, field, fields

import yaml

from rev_msgs_py import topics
from sim_bridge.files import config_file


@dataclass
class CameraConfig:
    """Fixed RGB-D camera looking down at the workspace (paper: top-down sensor).

    Args:
        width: image width in px.
        height: image height in px.
        fov_deg: vertical field of view in degrees (square pixels).
        eye: (3,) camera centre in base_link, m.
        target: (3,) point the optical axis passes through, base_link, m.
        up: (3,) world direction that appears as 'up' in the image.
        near: near clipping plane, m.
        far: far clipping plane, m.
        frame_id: optical frame name (x right, y down, z forward).
    """

    width: int = topics.SIM_IMAGE_SIZE_PX
    height: int = topics.SIM_IMAGE_SIZE_PX
    fov_deg: float = 56.0
    eye: tuple = (0.60, 0.0, 0.85)
    target: tuple = (0.12, 0.0, 0.0)
    up: tuple = (-1.0, 0.0, 0.0)
    near: float = 0.05
    far: float = 2.5
    frame_id: str = topics.CAMERA_OPTICAL_FRAME

    def __post_init__(self):
        if self.width < 8 or self.height < 8:
            raise ValueError(f'camera image too small: {self.width}x{self.height}')
        if not 0.0 < self.near < self.far:
            raise ValueError('camera needs 0 < near < far')


@dataclass
class SimConfig:
    """PyBullet world settings.

    Args:
        physics_hz: physics steps per second.
        solver_iterations: constraint solver iterations (200 keeps fingers out of the cube).
        gravity: gravity along z, m/s^2.
        urdf: robot description, relative to config/ (or absolute).
        home_q: (6,) joint positions after reset, rad.
        home_gripper_m: gripper opening after reset, m.
        pad_friction: lateral friction of the finger pads.
        object_friction: lateral friction of the manipulated objects.
        table_friction: lateral friction of the table top.
        grip_force_n: maximum force of each finger motor, N.
        finger_max_velocity: maximum speed of each finger, m/s.
        camera: the RGB-D camera.
    """

    physics_hz: float = 240.0
    solver_iterations: int = 200
    gravity: float = -9.81
    urdf: str = 'robots/piper.urdf'
    home_q: tuple = (0.0, 1.2, -1.2, 0.0, 1.1, 0.0)
    home_gripper_m: float = 0.08
    pad_friction: float = 1.0
    object_friction: float = 1.0
    table_friction: float = 0.5
    grip_force_n: float = 20.0
    finger_max_velocity: float = 0.05
    camera: CameraConfig = field(default_factory=CameraConfig)

    def __post_init__(self):
        if self.physics_hz <= 0 or self.solver_iterations < 1:
            raise ValueError('physics_hz and solver_iterations must be positive')
        if len(self.home_q) != 6:
            raise ValueError('home_q needs 6 values')

    @property
    def dt(self) -> float:
        """Physics time step, s."""
        return 1.0 / self.physics_hz


def _tuples(cls, raw: dict) -> dict:
    names = {f.name: f for f in fields(cls)}
    unknown = set(raw) - set(names)
    if unknown:
        raise ValueError(f'unknown {cls.__name__} keys: {sorted(unknown)}')
    return {k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()}


def load_sim_config(path=None) -> SimConfig:
    """Read config/sim.yaml (or `path`) into a SimConfig.

    Args:
        path: YAML file; defaults to config/sim.yaml.

    Returns:
        The SimConfig with its nested CameraConfig.
    """
    with open(path or config_file('sim.yaml'), encoding='utf-8') as f:
        raw = yaml.safe_load(f) or {}
    camera = CameraConfig(**_tuples(CameraConfig, raw.pop('camera', {}) or {}))
    return SimConfig(camera=camera, **_tuples(SimConfig, raw))
