"""Per-row summaries of evaluated roll-outs: RePR, SuR and SmS with Wilson intervals; numpy only.

A row groups the roll-outs of one (task, setting, method); the metrics are those of
`rev_core.metrics`. The roll-outs are any objects with the fields of
`rev_ros.evaluation.outcomes.EpisodeOutcome` that are read here.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from rev_core import metrics
from rev_core.metrics import PENETRATION_EPS_M

Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of a binomial proportion; (0, 1) for n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def summarise(outcomes, sms_lambda: float, eps: float = PENETRATION_EPS_M,
              failure_names: Sequence[str] = ()) -> list[dict]:
    """Rows {task, setting, method, episodes, RePR (+ RePR_ci), SuR (+ SuR_ci), SmS, jerk,
    mean_min_distance_m, wall_s_per_episode, failures {name: count}, mean_grasp_miss_offset_m}.

    Args:
        outcomes: roll-outs with task, setting, method, task_success, min_distance_m (m, None
            without a point), tcp_path (T, 3) m, dt s, failure, grasp_offset_m and wall_s.
        sms_lambda: lambda of the smoothness score, m.
        eps: a point counts as reached within this distance, m.
        failure_names: the order of the failure counts (names not listed follow as they come).

    Returns:
        One dict per (task, setting, method), in the order the groups first appear.
    """
    groups: dict[tuple, list] = {}
    for o in outcomes:
        groups.setdefault((o.task, o.setting, o.method), []).append(o)
    rows = []
    for (task, setting, method), group in groups.items():
        has_point = any(o.min_distance_m is not None for o in group)
        n = len(group)
        dist = np.array([(np.inf if o.min_distance_m is None else o.min_distance_m) if has_point else 0.0
                         for o in group])  # an episode that raised never reached its point
        succ = np.array([o.task_success for o in group], dtype=bool)
        paths = [o.tcp_path for o in group]
        moved = [p for p in paths if len(p) >= 4]  # an episode that raised has no path
        reached = dist <= eps
        ok = reached & succ
        failures = {name: 0 for name in failure_names}
        for o in group:
            if o.failure is not None:
                failures[o.failure] = failures.get(o.failure, 0) + 1
        offsets = [o.grasp_offset_m for o in group if o.failure == 'grasp_missed' and o.grasp_offset_m is not None]
        rows.append({
            'task': task, 'setting': setting, 'method': method, 'episodes': n,
            'RePR': float(np.mean(reached)) if has_point else None,
            'RePR_ci': list(wilson_interval(int(reached.sum()), n)) if has_point else None,
            'SuR': float(np.mean(ok)),
            'SuR_ci': list(wilson_interval(int(ok.sum()), n)),
            'SmS': (float(np.mean([metrics.smoothness(p, sms_lambda) for p, k in zip(paths, ok) if k]))
                    if ok.any() else None),
            'jerk': float(np.mean([metrics.rms_jerk(p, group[0].dt) for p in moved])) if moved else float('nan'),
            'mean_min_distance_m': float(np.mean(dist[np.isfinite(dist)])) if has_point and np.isfinite(dist).any()
            else None,
            'wall_s_per_episode': float(np.mean([o.wall_s for o in group])),
            'failures': {k: v for k, v in failures.items() if v},
            'mean_grasp_miss_offset_m': float(np.mean(offsets)) if offsets else None,
        })
    return rows
