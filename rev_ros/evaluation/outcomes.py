"""One evaluated roll-out (`EpisodeOutcome`), why it failed (`classify_failure`), and how outcomes are stored.

Failure classes, in the order that explains an episode (FAILURES): grasp_missed, dropped,
placed_outside_target, time_out, point_missed, other, and error (the episode raised; it is
scored as a failure instead of ending the run).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

EPSILON_M = 0.05  # a referring point counts as reached within this, m (rev_core.metrics.PENETRATION_EPS_M)
FAILURES = ('grasp_missed', 'dropped', 'placed_outside_target', 'time_out', 'point_missed', 'other', 'error')
LIFTED_M = 0.02   # object raised this much above its start counts as lifted
CLOSED_BELOW_M = 0.04  # commanded opening below this is 'closed'
GRASP_WINDOW_S = 1.0  # the grasp offset is the closest tcp approach this long after closing


@dataclass
class EpisodeOutcome:
    """One evaluated roll-out.

    Args:
        task: task name.
        setting: one of rev_ros.evaluation.grid.SETTINGS.
        method: one of rev_ros.evaluation.grid.METHODS.
        seed: scene seed.
        task_success: the task's own success check at the end.
        min_distance_m: closest tcp approach to the referring point(s) (the largest over several
            points; None for 'plain').
        tcp_path: (T, 3) executed tcp positions at the control rate.
        dt: control period, s.
        failure: None for a success (task and point), else one of FAILURES.
        grasp_offset_m: tcp-object distance when the gripper first closed (None if it never did).
        points: (M, 3) referring points of the episode.
        rep: repeat index: the sampler noise of repeat r > 0 is seeded with (seed, r) instead
            of seed (`rev eval --repeats`, for the trajectory figure).
        slots: TPP slot k of each point at the end of the episode (ReV's heads; [] otherwise).
        gripper_changes: anchors of the executed history where the gripper command changed
            (ReV's heads; [] otherwise): with `slots`, where a point was visited relative to
            the grasp and the release.
        wall_s: seconds the roll-out took (shared by the settings of one roll-out of a
            point-blind method, grid.POINT_BLIND).
        error: the exception of an episode that raised (failure 'error'), else None.
    """

    task: str
    setting: str
    method: str
    seed: int
    task_success: bool
    min_distance_m: float | None
    tcp_path: np.ndarray
    dt: float
    failure: str | None = None
    grasp_offset_m: float | None = None
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    rep: int = 0
    slots: list = field(default_factory=list)
    gripper_changes: list = field(default_factory=list)
    wall_s: float = 0.0
    error: str | None = None


def slot_record(policy) -> tuple[list, list]:
    """(slots, gripper_changes) of a ReV-headed policy after its episode; ([], []) for others."""
    from rev_core import actions as A
    inner = getattr(policy, 'policy', policy)  # WithheldPointPolicy wraps one
    if not hasattr(inner, 'ks') or not getattr(inner, '_history', None):
        return [], []
    changes = A.gripper_change_indices(np.asarray(inner.history)[:, A.GRIPPER])
    return [None if k is None else int(k) for k in inner.ks], [int(c) for c in changes]


@dataclass
class EpisodeTrace:
    """What the failure classification looks at (all at the control rate unless noted).

    Args:
        kind: task kind ('pick_place', 'lift', 'push').
        tcp: (T, 3) tcp positions, m.
        target_opening: (S,) commanded gripper openings per control step, m.
        object_start: (3,) object centre at the start, m.
        object_path: (C, 3) object centre at every chunk boundary and at the end, m.
        object_end: (3,) object centre at the end, m.
        finished: the policy emitted its last segment within the step limit.
        task_success: the task's own rule.
        point_ok: every referring point reached (True without points).
        dt: control period of tcp and target_opening, s.
    """

    kind: str
    tcp: np.ndarray
    target_opening: np.ndarray
    object_start: np.ndarray
    object_path: np.ndarray
    object_end: np.ndarray
    finished: bool
    task_success: bool
    point_ok: bool
    dt: float = 1.0 / 30.0


def grasp_offset(trace: EpisodeTrace, window_s: float = GRASP_WINDOW_S) -> float | None:
    """tcp-object distance (m) where the fingers came together, None when it never closes.

    The gripper is commanded closed while the arm is still descending (the measured tcp lags
    the command and the fingers take about 0.8 s to close), so the offset is the tcp's closest
    approach to the object's start centre within `window_s` after the first closing command. A
    centred grasp reads about 1.5 cm (the expert grasps 1.5 cm above the cube's centre).
    """
    closed = np.flatnonzero(np.asarray(trace.target_opening) < CLOSED_BELOW_M)
    if trace.kind == 'push' or not len(closed):
        return None
    first = min(int(closed[0]), len(trace.tcp) - 1)
    last = min(first + int(round(window_s / trace.dt)) + 1, len(trace.tcp))
    return float(np.linalg.norm(trace.tcp[first:last] - trace.object_start, axis=1).min())


def classify_failure(trace: EpisodeTrace) -> str | None:
    """None for a success, else the first failure that explains it (FAILURES order).

    grasp_missed: the object was never lifted (push: never moved 1 cm); dropped: lifted, then
    back near its start height while the gripper was still commanded closed (lift: not held
    at the end); placed_outside_target: released or pushed but not in the target;
    time_out: the policy had not finished within the step limit; point_missed: the task
    succeeded but a referring point was not reached.
    """
    if trace.task_success and trace.point_ok:
        return None
    if trace.task_success:
        return 'point_missed'
    if not trace.finished:
        return 'time_out'
    z0, path = trace.object_start[2], np.vstack([trace.object_path, trace.object_end[None]])
    if trace.kind == 'push':
        moved = np.linalg.norm(path[:, :2] - trace.object_start[:2], axis=1).max()
        return 'grasp_missed' if moved < 0.01 else 'placed_outside_target'
    lifted = path[:, 2] > z0 + LIFTED_M
    if not lifted.any():
        return 'grasp_missed'
    if trace.kind == 'lift':
        return 'dropped'
    still_closed = float(np.asarray(trace.target_opening)[-1]) < CLOSED_BELOW_M
    fell = trace.object_end[2] < z0 + 0.5 * LIFTED_M
    return 'dropped' if fell and still_closed else 'placed_outside_target'


def outcome_records(outcomes):
    """JSON-friendly dicts of the outcomes (paths in the sidecar, see `save_paths`)."""
    out = []
    for o in outcomes:
        d = {k: v for k, v in asdict(o).items() if k not in ('tcp_path', 'points')}
        d['points'] = np.asarray(o.points).tolist()
        out.append(d)
    return out


def path_key(method: str, setting: str, seed: int, rep: int = 0) -> str:
    """Key of an episode's tcp path in the paths sidecar ('method|setting|seed', '|rep' for rep > 0)."""
    return f'{method}|{setting}|{int(seed)}' + (f'|{int(rep)}' if rep else '')


def save_paths(path, outcomes) -> None:
    """Write every tcp path (T, 3) and the points (M, 3) into an .npz sidecar."""
    arrays = {}
    for o in outcomes:
        key = path_key(o.method, o.setting, o.seed, o.rep)
        arrays['tcp:' + key] = np.asarray(o.tcp_path, dtype=np.float32)
        arrays['points:' + key] = np.asarray(o.points, dtype=np.float32).reshape(-1, 3)
    np.savez_compressed(path, **arrays)
