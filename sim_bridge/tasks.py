"""Task definitions (one YAML per task in config/tasks/) and their success rules.

Horizons follow the project's definition N = (N1 - 1) * (N2 - 1) + 1: N1 anchors, one every
N2 - 1 fine steps of dt seconds, so an episode's plan spans (N - 1) * dt seconds.
A `-via` suffix (`load_task('pick_place-via')`) turns on the referring-point variant.
"""
from dataclasses import dataclass, fields, replace

import numpy as np
import yaml

from sim_bridge.files import config_file

KINDS = ('pick_place', 'lift', 'push')
VIA_SUFFIX = '-via'


GRASP_YAWS = ('object', 'tangential')


@dataclass
class TaskConfig:
    """One manipulation task (mirrored 1:1 by config/tasks/<name>.yaml).

    Args:
        name: task name (file stem).
        kind: one of KINDS; selects scene, success rule and expert script.
        N: fine steps of a demonstration, (N1 - 1) * (N2 - 1) + 1.
        N1: anchors per trajectory.
        N2: fine steps per segment, both anchors included.
        dt: seconds per fine step (control period).
        max_episode_s: hard episode limit for policies, s.
        object_size_m: edge of the manipulated cube, m.
        object_mass_kg: mass of the cube, kg.
        object_radius_m: (min, max) distance of the cube from the base axis, m.
        object_angle_deg: (min, max) azimuth of the cube around the base, deg (0 = straight ahead).
        object_yaw_deg: (min, max) yaw of the cube about z, deg.
        goal_radius_m: radius of the plate / target zone, m (unused by lift).
        goal_distance_m: (min, max) distance from cube to goal centre, m.
        goal_region_radius_m: (min, max) allowed distance of the goal from the base axis, m.
        lift_height_m: cube centre height that counts as lifted, m (lift only).
        gripper_open_min_m: opening that counts as 'gripper open' for success, m.
        via: True for the referring-point variant.
        via_sigma_m: (3,) std of the Gaussian around the via centroid, m.
        via_lift_m: height of the centroid above the tcp/object midpoint, m.
        via_min_height_m: lowest allowed via point, m above the table.
        via_max_reach_m: via points are clipped inside this distance from the shoulder, m.
        via_success_radius_m: the tcp must pass within this distance of the point, m.
        grasp_yaw: how the scripted expert turns the fingers to the object: 'object' (along the
            object's face normal nearest the tangential direction, so the grasp follows the
            object's yaw) or 'tangential' (tangential whatever the yaw; a 4 cm cube's 5.7 cm
            diagonal fits the 8 cm opening and the fingers hold it across faces or edges, so a
            policy need not see the yaw of a 6 px cube).
    """

    name: str
    kind: str
    N: int
    N1: int
    N2: int
    dt: float = 1.0 / 30.0
    max_episode_s: float = 8.0
    object_size_m: float = 0.04
    object_mass_kg: float = 0.1
    object_radius_m: tuple = (0.2, 0.3)
    object_angle_deg: tuple = (-30.0, 30.0)
    object_yaw_deg: tuple = (-45.0, 45.0)
    goal_radius_m: float = 0.06
    goal_distance_m: tuple = (0.12, 0.2)
    goal_region_radius_m: tuple = (0.18, 0.34)
    lift_height_m: float = 0.1
    gripper_open_min_m: float = 0.05
    via: bool = False
    via_sigma_m: tuple = (0.03, 0.03, 0.02)
    via_lift_m: float = 0.05
    via_min_height_m: float = 0.05
    via_max_reach_m: float = 0.5
    via_success_radius_m: float = 0.05
    grasp_yaw: str = 'object'

    def __post_init__(self):
        if self.grasp_yaw not in GRASP_YAWS:
            raise ValueError(f'grasp_yaw must be one of {GRASP_YAWS}, got {self.grasp_yaw!r}')
        if self.kind not in KINDS:
            raise ValueError(f'unknown task kind {self.kind!r}; expected one of {KINDS}')
        if self.N1 < 2 or self.N2 < 2:
            raise ValueError('N1 and N2 must be >= 2')
        if self.N != (self.N1 - 1) * (self.N2 - 1) + 1:
            raise ValueError(f'N={self.N} breaks N = (N1-1)*(N2-1)+1 = {(self.N1 - 1) * (self.N2 - 1) + 1}')
        if self.dt <= 0 or self.max_episode_s < (self.N - 1) * self.dt:
            raise ValueError('dt must be > 0 and max_episode_s must cover the N steps')

    @property
    def duration_s(self) -> float:
        """Length of a demonstration, (N - 1) * dt seconds."""
        return (self.N - 1) * self.dt

    @property
    def max_steps(self) -> int:
        """Control steps allowed by max_episode_s."""
        return int(round(self.max_episode_s / self.dt))


def task_names():
    """Names of the tasks defined in config/tasks/ (without the -via variants)."""
    return sorted(p.stem for p in config_file('tasks').glob('*.yaml'))


def load_task(name: str, path=None) -> TaskConfig:
    """Read config/tasks/<name>.yaml; `<name>-via` returns the referring-point variant.

    Args:
        name: task name, optionally with the '-via' suffix.
        path: explicit YAML file (overrides the lookup by name).

    Returns:
        The TaskConfig.
    """
    via = name.endswith(VIA_SUFFIX)
    base = name[:-len(VIA_SUFFIX)] if via else name
    with open(path or config_file('tasks', f'{base}.yaml'), encoding='utf-8') as f:
        raw = yaml.safe_load(f) or {}
    known = {f.name for f in fields(TaskConfig)}
    unknown = set(raw) - known
    if unknown:
        raise ValueError(f'unknown keys in task {base}: {sorted(unknown)}')
    task = TaskConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()})
    return replace(task, name=name, via=True) if via else task


def pick_place_success(task: TaskConfig, cube_pos, plate_pos, plate_top_z: float, gripper_m: float) -> bool:
    """Cube resting on the plate (centre within the plate radius, not held up) and gripper open.

    Args:
        cube_pos: (3,) cube centre, m.
        plate_pos: (3,) plate centre, m.
        plate_top_z: height of the plate's top face, m.
        gripper_m: current gripper opening, m.
    """
    cube_pos, plate_pos = np.asarray(cube_pos), np.asarray(plate_pos)
    inside = np.linalg.norm(cube_pos[:2] - plate_pos[:2]) <= task.goal_radius_m
    resting = cube_pos[2] <= plate_top_z + 0.5 * task.object_size_m + 0.01
    return bool(inside and resting and gripper_m >= task.gripper_open_min_m)


def lift_success(task: TaskConfig, cube_pos) -> bool:
    """Cube centre at least lift_height_m above the table."""
    return bool(np.asarray(cube_pos)[2] >= task.lift_height_m)


def push_success(task: TaskConfig, block_pos, zone_pos) -> bool:
    """Block centre inside the target zone (horizontal distance <= goal radius) and on the table."""
    block_pos, zone_pos = np.asarray(block_pos), np.asarray(zone_pos)
    inside = np.linalg.norm(block_pos[:2] - zone_pos[:2]) <= task.goal_radius_m
    return bool(inside and block_pos[2] <= task.object_size_m)
