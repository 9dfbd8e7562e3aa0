"""`rev report`: results.json files of `rev eval` -> the README's Markdown table and figures.

* `report.md`: one table over every results file (rows as `markdown_table`), each
  block headed by its checkpoint, seeds, episodes per row and the command that made it.
* `sur_repr.png`: SuR and RePR bars with their Wilson 95% intervals, per setting (groups) and
  method (bars), one panel pair per task.
* `trajectories_<task>_<setting>.png`: top (x-y) and side (x-z) views of up to 10 tcp paths per
  method on one seed (the sampler repeats of `rev eval --repeats 10`; without repeats the
  first 10 seeds), the referring point drawn, like the paper's qualitative figure; paths
  come from results_paths.npz.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rev_ros.evaluation.outcomes import path_key

PATHS_FILE = 'results_paths.npz'
TRAJECTORIES_PER_METHOD = 10


def _pct_ci(x, ci):
    return '-' if x is None else f'{100 * x:.0f}% ({100 * ci[0]:.0f}-{100 * ci[1]:.0f})'


def _failures(counts: dict, grasp_offset_m=None) -> str:
    """'grasp 6 (2.1 cm) point 1': counts per failure, the mean tcp-object offset of the missed grasps."""
    short = {'grasp_missed': 'grasp', 'dropped': 'drop', 'placed_outside_target': 'place', 'time_out': 'time',
             'point_missed': 'point', 'other': 'other', 'error': 'error'}
    parts = []
    for k, v in counts.items():
        extra = f' ({100 * grasp_offset_m:.1f} cm)' if k == 'grasp_missed' and grasp_offset_m is not None else ''
        parts.append(f'{short.get(k, k)} {v}{extra}')
    return ' '.join(parts) or '-'


def markdown_table(rows) -> str:
    """The rows as a Markdown table (RePR and SuR with their Wilson 95% intervals; failures as counts,
    grasp misses with their mean tcp-object offset when the gripper closed)."""
    lines = ['| task | setting | method | episodes | RePR (95% CI) | SuR (95% CI) | SmS | RMS jerk (m/s^3) '
             '| mean min dist (cm) | failures |',
             '|---|---|---|---:|---:|---:|---:|---:|---:|---|']
    for r in rows:
        sms = '-' if r['SmS'] is None or not np.isfinite(r['SmS']) else f'{r["SmS"]:.4f}'
        dist = '-' if r['mean_min_distance_m'] is None else f'{100 * r["mean_min_distance_m"]:.1f}'
        repr_ci, sur_ci = _pct_ci(r['RePR'], r.get('RePR_ci') or (0, 1)), _pct_ci(r['SuR'], r.get('SuR_ci') or (0, 1))
        lines.append(f'| {r["task"]} | {r["setting"]} | {r["method"]} | {r["episodes"]} | {repr_ci} | {sur_ci} | '
                     f'{sms} | {r["jerk"]:.2f} | {dist} | '
                     f'{_failures(r.get("failures", {}), r.get("mean_grasp_miss_offset_m"))} |')
    return '\n'.join(lines)


def load_results(dirs) -> list[dict]:
    """[{'dir', 'meta', 'rows', 'episodes'}] of every DIR/results.json (FileNotFoundError names it)."""
    out = []
    for d in dirs:
        path = Path(d) / 'results.json' if Path(d).is_dir() else Path(d)
        if not path.is_file():
            raise FileNotFoundError(f'no results.json at {path}')
        data = json.loads(path.read_text())
        data['dir'] = path.parent
        out.append(data)
    return out


def markdown_report(results) -> str:
    """The Markdown tables with a provenance line per results file."""
    blocks = []
    for r in results:
        m = r['meta']
        seeds = m.get('seeds', [])
        span = f'seeds {seeds[0]}..{seeds[-1]}' if seeds else 'no seeds'
        line = (f'Task `{m.get("task")}`, checkpoint `{m.get("checkpoint")}`'
                + (f', dp checkpoint `{m["dp_checkpoint"]}`' if m.get('dp_checkpoint') else '')
                + f', {span} ({len(seeds) * m.get("repeats", 1)} episodes per row'
                + (f', {m["repeats"]} sampler repeats per seed' if m.get('repeats', 1) > 1 else '')
                + f'), {m.get("path", "in-process")} path'
                + (f', guided on the {m["guided_on"]} (scale {m.get("guidance_scale")})' if m.get('guided_on') else '')
                + (f', {m["wall_s"]} s with {m.get("workers", 1)} workers' if 'wall_s' in m else '') + '.')
        if m.get('command'):
            line += f'\nReproduce: `{m["command"]}`'
        blocks.append(line + '\n\n' + markdown_table(r['rows']))
    return '\n\n'.join(blocks) + '\n'


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def bar_figure(results, path: Path) -> Path:
    """SuR / RePR bars with Wilson intervals per setting and method; one row of panels per task."""
    plt = _plt()
    rows = [row for r in results for row in r['rows']]
    tasks = list(dict.fromkeys(row['task'] for row in rows))
    fig, axes = plt.subplots(len(tasks), 2, figsize=(13, 3.6 * len(tasks)), squeeze=False)
    for t, task in enumerate(tasks):
        mine = [row for row in rows if row['task'] == task]
        settings = list(dict.fromkeys(row['setting'] for row in mine))
        methods = list(dict.fromkeys(row['method'] for row in mine))
        width = 0.8 / max(1, len(methods))
        for col, metric in enumerate(('SuR', 'RePR')):
            ax = axes[t][col]
            for j, method in enumerate(methods):
                xs, ys, lo, hi = [], [], [], []
                for s, setting in enumerate(settings):
                    row = next((r for r in mine if r['setting'] == setting and r['method'] == method), None)
                    if row is None or row.get(metric) is None:
                        continue
                    ci = row.get(f'{metric}_ci') or [row[metric], row[metric]]
                    xs.append(s + (j - (len(methods) - 1) / 2) * width)
                    ys.append(100 * row[metric])
                    lo.append(100 * (row[metric] - ci[0]))
                    hi.append(100 * (ci[1] - row[metric]))
                if xs:
                    ax.bar(xs, ys, width, yerr=[lo, hi], capsize=2, label=method)
            ax.set_xticks(range(len(settings)), settings, rotation=30, ha='right')
            ax.set_ylim(0, 105)
            ax.set_ylabel(f'{metric} (%)')
            ax.set_title(f'{task}: {metric} with Wilson 95% intervals')
            ax.grid(axis='y', alpha=0.3)
        axes[t][1].legend(fontsize=7, ncol=2, loc='upper right')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _episode_paths(result, setting: str):
    """({method: [(tcp (T, 3), points (M, 3))]}, caption) of one setting, up to 10 per method:
    the repeats of the first seed run with `rev eval --repeats` > 1 (one seed, as the paper's
    figure), else the first 10 seeds (the same seeds for every method)."""
    npz = Path(result['dir']) / PATHS_FILE
    if not npz.is_file():
        return {}, ''
    data = np.load(npz)
    eps = [e for e in result['episodes'] if e['setting'] == setting]
    repeated = sorted({e['seed'] for e in eps if e.get('rep', 0) > 0})
    if repeated:
        chosen = [e for e in eps if e['seed'] == repeated[0] and e.get('rep', 0) < TRAJECTORIES_PER_METHOD]
        caption = f'seed {repeated[0]}, {TRAJECTORIES_PER_METHOD} sampler seeds'
    else:
        seeds = sorted({e['seed'] for e in eps})[:TRAJECTORIES_PER_METHOD]
        chosen = [e for e in eps if e['seed'] in seeds and e.get('rep', 0) == 0]
        caption = f'seeds {seeds[0]}..{seeds[-1]}' if seeds else ''
    out = {}
    for e in chosen:
        key = path_key(e['method'], setting, e['seed'], e.get('rep', 0))
        if 'tcp:' + key in data:
            out.setdefault(e['method'], []).append((data['tcp:' + key], data['points:' + key]))
    return out, caption


def trajectory_figure(result, setting: str, path: Path) -> Path | None:
    """Top and side views of the tcp paths of every method on `setting`; None without paths."""
    paths, caption = _episode_paths(result, setting)
    if not paths:
        return None
    plt = _plt()
    fig, (top, side) = plt.subplots(1, 2, figsize=(12, 5))
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    drawn_points = set()
    for n, (method, items) in enumerate(paths.items()):
        c = colours[n % len(colours)]
        for k, (tcp, points) in enumerate(items):
            label = method if k == 0 else None
            top.plot(tcp[:, 0], tcp[:, 1], color=c, alpha=0.6, lw=1, label=label)
            side.plot(tcp[:, 0], tcp[:, 2], color=c, alpha=0.6, lw=1, label=label)
            for p in np.asarray(points).reshape(-1, 3):
                if tuple(np.round(p, 4)) in drawn_points:
                    continue
                drawn_points.add(tuple(np.round(p, 4)))
                top.scatter(p[0], p[1], color='red', marker='*', s=90, zorder=5)
                side.scatter(p[0], p[2], color='red', marker='*', s=90, zorder=5)
    task = result['meta'].get('task')
    top.set(xlabel='x (m)', ylabel='y (m)', title=f'{task} / {setting}: top view ({caption})')
    side.set(xlabel='x (m)', ylabel='z (m)', title='side view; red star = referring point')
    top.set_aspect('equal', adjustable='datalim')
    side.set_aspect('equal', adjustable='datalim')
    top.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(dirs, out_dir, settings=('detour', 'via')) -> dict:
    """Write report.md and the figures into out_dir; {'markdown': str, 'files': [paths]}."""
    results = load_results(dirs)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    text = markdown_report(results)
    (out / 'report.md').write_text(text)
    files = [out / 'report.md', bar_figure(results, out / 'sur_repr.png')]
    for r in results:
        for setting in settings:
            f = trajectory_figure(r, setting, out / f'trajectories_{r["meta"].get("task")}_{setting}.png')
            if f is not None:
                files.append(f)
    return {'markdown': text, 'files': [str(f) for f in files]}
