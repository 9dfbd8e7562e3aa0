"""Referring-point generators for the -via tasks and the robustness studies (paper appendix).

* via_point: Gaussian around a centroid derived from the initial configuration (the point
  between the initial tcp and the object, lifted), clipped into the reachable workspace.
* ood_points: feasible but out-of-distribution points, offset horizontally from the
  tcp-object midpoint perpendicular to the approach direction by growing distances.
* infeasible_points: points no successful execution can pass (under the table, out of reach).
All points are (3,) in base_link, m; the table top is z = 0.
"""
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
