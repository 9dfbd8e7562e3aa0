"""Referring-point generators for the -via tasks and the robustness studies (paper appendix).

* via_point: Gaussian around a centroid derived from the initial configuration (the point
  between the initial tcp and the object, lifted), clipped into the reachable workspace.
* ood_points: feasible but out-of-distribution points, offset horizontally from the
  tcp-object midpoint perpendicular to the approach direction by growing distances.
* infeasible_points: points no successful execution can pass (under the table, out of reach).
* The settings registry (`SETTINGS`, `register_setting`, `make_setting`): every evaluation
  setting is a function SceneFacts -> ReferringSetting (a list of points and an optional
  motion), so settings with several or moving points plug in beside the single-point ones:

    plain         no point
    via           the -via task's Gaussian point around the via centroid
    ood_<d>       d = 0.1 .. 0.4 m from the via centroid, in a direction (deterministic per seed)
                  where the point is >= 5 cm above the table and reachable by the IK with the
                  tcp orientations the task uses (SceneFacts.reachable)
    detour        a point the scripted expert's executed tcp path misses by >= 8 cm, between
                  start and goal, reachable likewise (SceneFacts.expert_path)
    under_table, out_of_reach   infeasible (unchanged)

  Reachability and the expert's path need the arm model and the rollout, which live in
  rev_ros; sim_bridge never imports rev_ros, so they arrive as callbacks in SceneFacts
  (`rev_ros.evaluation.settings.scene_facts` builds them).
All points are (3,) in base_link, m; the table top is z = 0.
"""
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

SHOULDER = np.array([0.0, 0.0, 0.123])  # m, joint2 axis above base_link
MIN_RADIUS_M = 0.12  # m, keep points clear of the robot's own column
OOD_OFFSETS_M = (0.1, 0.2, 0.3, 0.4)
UNDER_TABLE_Z = -0.1
OUT_OF_REACH_Z = 2.0
VIA_STREAM = 7919  # mixes into the seed so via points do not correlate with the layout


def via_rng(seed: int) -> np.random.Generator:
    """Generator for the via point of episode `seed` (independent of the layout stream)."""
    return np.random.default_rng([int(seed), VIA_STREAM])


def via_centroid(task, tcp_position, object_position) -> np.ndarray:
    """Midpoint between the initial tcp and the object, lifted by task.via_lift_m."""
    mid = 0.5 * (np.asarray(tcp_position, dtype=float) + np.asarray(object_position, dtype=float))
    return mid + np.array([0.0, 0.0, task.via_lift_m])


def clip_to_workspace(point, min_height_m: float, max_reach_m: float) -> np.ndarray:
    """Clip a point above min_height_m, within max_reach_m of the shoulder, and outside MIN_RADIUS_M."""
    p = np.asarray(point, dtype=float).copy()
    p[2] = max(p[2], min_height_m)
    r = float(np.hypot(p[0], p[1]))
    if r < MIN_RADIUS_M:
        direction = p[:2] / r if r > 1e-9 else np.array([1.0, 0.0])
        p[:2] = MIN_RADIUS_M * direction
    rel = p - SHOULDER
    dist = float(np.linalg.norm(rel))
    if dist > max_reach_m:
        p = SHOULDER + rel * (max_reach_m / dist)
        p[2] = max(p[2], min_height_m)
    return p


def via_point(task, rng: np.random.Generator, tcp_position, object_position) -> np.ndarray:
    """One referring point for a -via task.

    Args:
        task: TaskConfig (via_sigma_m, via_lift_m, via_min_height_m, via_max_reach_m).
        rng: numpy Generator (e.g. via_rng(seed)).
        tcp_position: (3,) initial tcp position, m.
        object_position: (3,) initial object centre, m.

    Returns:
        (3,) point in base_link, m.
    """
    centre = via_centroid(task, tcp_position, object_position)
    sample = centre + rng.normal(0.0, 1.0, 3) * np.asarray(task.via_sigma_m, dtype=float)
    return clip_to_workspace(sample, task.via_min_height_m, task.via_max_reach_m)


def ood_points(tcp_position, object_position, offsets=OOD_OFFSETS_M, side=None, rng=None) -> np.ndarray:
    """Feasible out-of-distribution points beside the tcp -> object approach.

    Args:
        tcp_position: (3,) initial tcp position, m.
        object_position: (3,) object centre, m.
        offsets: horizontal distances from the midpoint, m.
        side: +1 / -1 picks the side (left / right of the approach direction); None lets `rng`
            choose, or without rng the side nearer to the robot's x axis (better reachable).
        rng: optional numpy Generator for a random side.

    Returns:
        (len(offsets), 3) points in base_link, m (height of the midpoint, at least 5 cm).
    """
    tcp, obj = np.asarray(tcp_position, dtype=float), np.asarray(object_position, dtype=float)
    mid = 0.5 * (tcp + obj)
    mid[2] = max(mid[2], 0.05)
    approach = obj[:2] - tcp[:2]
    norm = float(np.linalg.norm(approach))
    approach = approach / norm if norm > 1e-9 else np.array([1.0, 0.0])
    perp = np.array([-approach[1], approach[0], 0.0])
    if side is None:
        side = (1 if rng.random() < 0.5 else -1) if rng is not None else (1 if mid[1] * perp[1] <= 0 else -1)
    return np.array([mid + side * d * perp for d in offsets])


def infeasible_points(object_position=None) -> dict:
    """Points no successful execution can pass.

    Args:
        object_position: (3,) object centre; defaults to a point 0.25 m ahead of the base.

    Returns:
        {'under_table': (3,) z = -0.1 m below the object, 'out_of_reach': (3,) 2 m high above it}.
    """
    obj = np.array([0.25, 0.0, 0.02]) if object_position is None else np.asarray(object_position, dtype=float)
    return {'under_table': np.array([obj[0], obj[1], UNDER_TABLE_Z]),
            'out_of_reach': np.array([obj[0], obj[1], OUT_OF_REACH_Z])}


def episode_via_point(world, seed: int) -> np.ndarray:
    """The via point of episode `seed` of a freshly reset SimWorld (initial tcp + object)."""
    return via_point(world.task, via_rng(seed), world.tcp_pose()[:3], world.object_position())


# ------------------------------------------------------------------------------ settings registry
OOD_STREAM, DETOUR_STREAM = 104729, 130363  # mixed into the seed: independent of layout and via
MIN_POINT_HEIGHT_M = 0.05
OOD_CANDIDATES = 256  # directions tried per OOD point before giving up
DETOUR_MIN_MISS_M = 0.08
DETOUR_OFFSET_M = (0.09, 0.16)  # offset from the expert's path point, m
DETOUR_PROGRESS = (0.2, 0.8)  # where along the expert's path the offset starts
DETOUR_CANDIDATES = 256


@dataclass
class SceneFacts:
    """What a setting may look at in a freshly reset scene.

    Args:
        task: TaskConfig.
        seed: scene seed.
        tcp_pose7: (7,) initial tcp pose.
        object_position: (3,) initial object centre, m.
        goal_position: (3,) plate / zone centre, or None (lift).
        reachable: p (3,) -> bool, the IK reaches p with the task's tcp orientations (None: skip).
        expert_path: () -> (T, 3) the scripted expert's executed tcp path for this seed (None: n/a).
    """

    task: object
    seed: int
    tcp_pose7: np.ndarray
    object_position: np.ndarray
    goal_position: np.ndarray | None = None
    reachable: Callable | None = None
    expert_path: Callable | None = None


@dataclass
class ReferringSetting:
    """The referring points of one setting in one scene.

    Args:
        points: (M, 3) points in the order the tcp should pass them, m (M = 0: none).
        motion: optional t_s -> (M, 3) points at time t_s for moving points (None: static).
        feasible: False for the settings no successful execution can satisfy.
    """

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    motion: Callable | None = None
    feasible: bool = True

    @property
    def point(self):
        """(3,) the first point, or None."""
        return None if len(self.points) == 0 else np.asarray(self.points[0])


SETTINGS: dict = {}


def register_setting(name: str, fn: Callable) -> None:
    """Add a setting: fn(SceneFacts) -> ReferringSetting (a name may be registered once)."""
    if name in SETTINGS:
        raise ValueError(f'setting {name!r} is already registered')
    SETTINGS[name] = fn


def setting_names() -> tuple:
    """The registered setting names, in registration order."""
    return tuple(SETTINGS)


def make_setting(name: str, facts: SceneFacts) -> ReferringSetting:
    """The ReferringSetting of `name` for a scene (KeyError names the known settings)."""
    if name not in SETTINGS:
        raise KeyError(f'unknown setting {name!r}; known: {list(SETTINGS)}')
    return SETTINGS[name](facts)


def _one(point, feasible=True) -> ReferringSetting:
    return ReferringSetting(np.asarray(point, dtype=float).reshape(1, 3), None, feasible)


def unit_directions(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3) directions uniform on the sphere."""
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def ood_point(facts: SceneFacts, distance_m: float) -> np.ndarray:
    """A feasible point at exactly `distance_m` from the via centroid (deterministic per seed).

    Directions are drawn uniformly on the sphere from a generator of (seed, distance); the
    first one whose point is >= 5 cm above the table, outside the robot's column
    (MIN_RADIUS_M) and reachable (facts.reachable) is taken.

    Raises:
        RuntimeError when none of OOD_CANDIDATES directions is feasible.
    """
    centre = via_centroid(facts.task, facts.tcp_pose7[:3], facts.object_position)
    rng = np.random.default_rng([int(facts.seed), OOD_STREAM, int(round(distance_m * 1000))])
    for u in unit_directions(rng, OOD_CANDIDATES):
        p = centre + distance_m * u
        if p[2] < MIN_POINT_HEIGHT_M or np.hypot(p[0], p[1]) < MIN_RADIUS_M:
            continue
        if facts.reachable is None or facts.reachable(p):
            return p
    raise RuntimeError(f'no feasible ood point at {distance_m} m for seed {facts.seed}')


def path_distance(path, point) -> float:
    """Distance (m) from a point (3,) to a polyline path (T, 3), segments included."""
    path, q = np.asarray(path, dtype=float).reshape(-1, 3), np.asarray(point, dtype=float)
    if len(path) == 1:
        return float(np.linalg.norm(path[0] - q))
    a, b = path[:-1], path[1:]
    ab = b - a
    t = np.clip(np.einsum('ij,ij->i', q - a, ab) / np.maximum(np.einsum('ij,ij->i', ab, ab), 1e-12), 0, 1)
    return float(np.min(np.linalg.norm(a + t[:, None] * ab - q, axis=1)))


def detour_point(facts: SceneFacts, min_miss_m: float = DETOUR_MIN_MISS_M) -> np.ndarray:
    """A point between start and goal that the expert's executed path misses by >= min_miss_m.

    A point of the expert's path is picked at a random progress in DETOUR_PROGRESS (by time),
    moved by a random direction times a length in DETOUR_OFFSET_M, and accepted when it is
    >= 5 cm above the table, outside the column, reachable and >= min_miss_m from the path.

    Raises:
        RuntimeError when no candidate qualifies.
    """
    path = np.asarray(facts.expert_path(), dtype=float)
    rng = np.random.default_rng([int(facts.seed), DETOUR_STREAM])
    for u in unit_directions(rng, DETOUR_CANDIDATES):
        s = rng.uniform(*DETOUR_PROGRESS)
        base = path[int(round(s * (len(path) - 1)))]
        p = base + rng.uniform(*DETOUR_OFFSET_M) * u
        if p[2] < MIN_POINT_HEIGHT_M or np.hypot(p[0], p[1]) < MIN_RADIUS_M:
            continue
        if path_distance(path, p) < min_miss_m:
            continue
        if facts.reachable is None or facts.reachable(p):
            return p
    raise RuntimeError(f'no detour point for seed {facts.seed}')


def _register_defaults() -> None:
    register_setting('plain', lambda f: ReferringSetting())
    register_setting('via', lambda f: _one(via_point(f.task, via_rng(f.seed), f.tcp_pose7[:3], f.object_position)))
    for d in OOD_OFFSETS_M:
        register_setting(f'ood_{d}', lambda f, d=d: _one(ood_point(f, d)))
    register_setting('detour', lambda f: _one(detour_point(f)))
    register_setting('under_table', lambda f: _one(infeasible_points(f.object_position)['under_table'], False))
    register_setting('out_of_reach', lambda f: _one(infeasible_points(f.object_position)['out_of_reach'], False))
    register_setting('two_points', lambda f: ReferringSetting(approach_points(f, 2)))
    register_setting('three_points', lambda f: ReferringSetting(approach_points(f, 3)))
    register_setting('moving', lambda f: moving_point(f))


MULTI_STREAM, MOVING_STREAM = 170647, 181081
MOVING_SPEED_MPS = (0.05, 0.10)


def approach_points(facts: SceneFacts, count: int) -> np.ndarray:
    """(count, 3) via-like points in approach order: centroids at fractions j / (count + 1) of the
    way from the initial tcp to the object, lifted by via_lift_m, each with the via Gaussian
    (via_sigma_m) and clipped like a via point (deterministic per seed)."""
    task, tcp, obj = facts.task, np.asarray(facts.tcp_pose7[:3], float), np.asarray(facts.object_position, float)
    rng = np.random.default_rng([int(facts.seed), MULTI_STREAM, count])
    out = []
    for j in range(1, count + 1):
        centre = tcp + (obj - tcp) * (j / (count + 1)) + np.array([0.0, 0.0, task.via_lift_m])
        sample = centre + rng.normal(0.0, 1.0, 3) * np.asarray(task.via_sigma_m, dtype=float)
        out.append(clip_to_workspace(sample, task.via_min_height_m, task.via_max_reach_m))
    return np.array(out)


def moving_point(facts: SceneFacts) -> ReferringSetting:
    """The via point moving along a horizontal line at 5-10 cm/s (random direction and speed per
    seed), clipped into the workspace like a via point; motion(t_s) -> (1, 3) (registered as
    'moving'; RePR there is taken against the point's position at the time of closest approach)."""
    task = facts.task
    start = via_point(task, via_rng(facts.seed), facts.tcp_pose7[:3], facts.object_position)
    rng = np.random.default_rng([int(facts.seed), MOVING_STREAM])
    angle, speed = rng.uniform(0.0, 2 * np.pi), rng.uniform(*MOVING_SPEED_MPS)
    velocity = speed * np.array([np.cos(angle), np.sin(angle), 0.0])

    def motion(t_s: float) -> np.ndarray:
        p = clip_to_workspace(start + velocity * float(t_s), task.via_min_height_m, task.via_max_reach_m)
        return p.reshape(1, 3)
    return ReferringSetting(start.reshape(1, 3), motion)


_register_defaults()
