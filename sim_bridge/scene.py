"""The task scene: table, objects and goal markers as PyBullet primitives, laid out from a seed.

The table top is the plane z = 0 of base_link; the robot base stands on it at the origin.
"""
from dataclasses import dataclass

import numpy as np
import pybullet as p

TABLE_HALF_EXTENTS = (0.55, 0.6, 0.02)
TABLE_CENTRE = (0.15, 0.0, -0.02)
PLATE_HEIGHT_M = 0.01
ZONE_HEIGHT_M = 0.002
CUBE_RGBA = (0.85, 0.15, 0.1, 1.0)
PLATE_RGBA = (0.2, 0.35, 0.85, 1.0)
ZONE_RGBA = (0.15, 0.75, 0.25, 1.0)
TABLE_RGBA = (0.75, 0.68, 0.55, 1.0)
MAX_LAYOUT_TRIES = 1000


@dataclass
class Layout:
    """Where a task's objects start.

    Args:
        object_position: (3,) cube centre, m.
        object_yaw: cube yaw about z, rad.
        goal_position: (3,) plate / zone centre on the table (z = 0), m, or None (lift).
    """

    object_position: np.ndarray
    object_yaw: float
    goal_position: np.ndarray | None


def _polar(rng, radius_range, angle_range_deg):
    r = rng.uniform(*radius_range)
    a = np.deg2rad(rng.uniform(*angle_range_deg))
    return np.array([r * np.cos(a), r * np.sin(a)])


def sample_layout(task, rng: np.random.Generator) -> Layout:
    """Random cube pose (and goal centre) for `task` from `rng`.

    Args:
        task: TaskConfig.
        rng: numpy Generator (seeded by the caller).

    Returns:
        The Layout; the goal lies goal_distance_m from the cube inside goal_region_radius_m.
    """
    xy = _polar(rng, task.object_radius_m, task.object_angle_deg)
    yaw = float(np.deg2rad(rng.uniform(*task.object_yaw_deg)))
    obj = np.array([xy[0], xy[1], 0.5 * task.object_size_m])
    if task.kind == 'lift':
        return Layout(obj, yaw, None)
    for _ in range(MAX_LAYOUT_TRIES):
        d = rng.uniform(*task.goal_distance_m)
        ang = rng.uniform(-np.pi, np.pi)
        goal = xy + d * np.array([np.cos(ang), np.sin(ang)])
        r, az = np.linalg.norm(goal), np.degrees(np.arctan2(goal[1], goal[0]))
        lo, hi = task.goal_region_radius_m
        a_lo, a_hi = task.object_angle_deg
        if lo <= r <= hi and a_lo - 10.0 <= az <= a_hi + 10.0:
            return Layout(obj, yaw, np.array([goal[0], goal[1], 0.0]))
    raise RuntimeError(f'no goal position found for task {task.name}')


def _body(client, shape, half_or_radius, rgba, position, mass=0.0, collide=True, yaw=0.0, height=None):
    if shape == p.GEOM_BOX:
        vis = p.createVisualShape(shape, halfExtents=half_or_radius, rgbaColor=rgba, physicsClientId=client)
        col = p.createCollisionShape(shape, halfExtents=half_or_radius, physicsClientId=client) if collide else -1
    else:
        vis = p.createVisualShape(shape, radius=half_or_radius, length=height, rgbaColor=rgba, physicsClientId=client)
        col = (p.createCollisionShape(shape, radius=half_or_radius, height=height, physicsClientId=client)
               if collide else -1)
    orn = p.getQuaternionFromEuler((0.0, 0.0, yaw))
    return p.createMultiBody(mass, col, vis, position, orn, physicsClientId=client)


def build_table(client, friction: float) -> int:
    """Static table whose top face is z = 0."""
    body = _body(client, p.GEOM_BOX, TABLE_HALF_EXTENTS, TABLE_RGBA, TABLE_CENTRE)
    p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    return body


def build_cube(client, task, layout: Layout, friction: float) -> int:
    """Dynamic cube of edge task.object_size_m at the layout pose."""
    half = [0.5 * task.object_size_m] * 3
    body = _body(client, p.GEOM_BOX, half, CUBE_RGBA, layout.object_position,
                 mass=task.object_mass_kg, yaw=layout.object_yaw)
    p.changeDynamics(body, -1, lateralFriction=friction, spinningFriction=0.001,
                     rollingFriction=0.0, physicsClientId=client)
    return body


def build_goal(client, task, layout: Layout) -> tuple:
    """Plate (pick_place, static, collides) or flat zone (push, visual only).

    Returns:
        (body id or None, top face height in m).
    """
    if layout.goal_position is None:
        return None, 0.0
    if task.kind == 'pick_place':
        pos = layout.goal_position + np.array([0.0, 0.0, 0.5 * PLATE_HEIGHT_M])
        body = _body(client, p.GEOM_CYLINDER, task.goal_radius_m, PLATE_RGBA, pos, height=PLATE_HEIGHT_M)
        p.changeDynamics(body, -1, lateralFriction=1.0, physicsClientId=client)
        return body, PLATE_HEIGHT_M
    pos = layout.goal_position + np.array([0.0, 0.0, 0.5 * ZONE_HEIGHT_M])
    body = _body(client, p.GEOM_CYLINDER, task.goal_radius_m, ZONE_RGBA, pos, collide=False, height=ZONE_HEIGHT_M)
    return body, 0.0
