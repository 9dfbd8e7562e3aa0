"""`rev eval` end to end: the grid from the arguments, the episodes (in-process or through the
nodes), the summary rows, and results.json / results.md."""
import json
import time
from pathlib import Path

from rev_ros.evaluation import harness as evaluation
from rev_ros.evaluation.harness import METHODS, SETTINGS, default_grid


def grid_from_args(args):
    """(method, setting) pairs asked for on the command line (default: the full grid)."""
    if args.settings is None and args.methods is None:
        return default_grid()
    settings = args.settings or list(SETTINGS)
    methods = args.methods or ['rev']
    for name in settings:
        if name not in SETTINGS:
            raise SystemExit(f'rev eval: unknown setting {name!r}; choose from {list(SETTINGS)}')
    for name in methods:
        if name not in METHODS:
            raise SystemExit(f'rev eval: unknown method {name!r}; choose from {list(METHODS)}')
    return [(m, s) for m in methods for s in settings]


def evaluate(args) -> int:
    """Run `rev eval` (args: its namespace), print the table, write results.{json,md}; exit code."""
    from rev_ros.paths import checkpoint_path
    checkpoint = Path(args.checkpoint) if args.checkpoint else checkpoint_path(args.task)
    seeds = list(range(args.seed0, args.seed0 + args.episodes))
    grid = grid_from_args(args)
    start = time.perf_counter()
    if args.ros:
        from rev_ros.evaluation.through_nodes import run_through_nodes
        outcomes = run_through_nodes(args.task, checkpoint, seeds, grid)
    else:
        outcomes = evaluation.run_in_process(args.task, checkpoint, seeds, grid)
    rows = evaluation.summarise(outcomes, args.sms_lambda)
    table = evaluation.markdown_table(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {'task': args.task, 'checkpoint': str(checkpoint), 'seeds': seeds, 'path': 'ros' if args.ros else 'in-process',
            'sms_lambda_m': args.sms_lambda, 'epsilon_m': evaluation.EPSILON_M,
            'wall_s': round(time.perf_counter() - start, 1)}
    (out / 'results.json').write_text(json.dumps({'meta': meta, 'rows': rows,
                                                  'episodes': evaluation.outcome_records(outcomes)}, indent=2))
    header = (f'Checkpoint `{checkpoint}`, task `{args.task}`, seeds {seeds[0]}..{seeds[-1]} '
              f'({len(seeds)} episodes per row), {meta["path"]} path, SmS lambda {args.sms_lambda} m.\n\n')
    (out / 'results.md').write_text(header + table + '\n')
    print(header + table)
    print(f'\nwritten: {out / "results.json"}, {out / "results.md"} ({meta["wall_s"]} s)')
    return 0
