"""`rev eval`: RePR / SuR / SmS on held-out seeds, printed and written as JSON + Markdown."""
import json
import time
from pathlib import Path


def add_parser(sub):
    """Register `rev eval`."""
    p = sub.add_parser('eval', help='evaluate a checkpoint: RePR, SuR, SmS per setting and method')
    p.add_argument('--task', default='pick_place')
    p.add_argument('--checkpoint', default='', help='checkpoint directory (default: the bundled one)')
    p.add_argument('--episodes', type=int, default=20, help='episodes (held-out seeds) per setting and method')
    p.add_argument('--seed0', type=int, default=10_000, help='first held-out seed (training uses 0..)')
    p.add_argument('--settings', nargs='*', default=None, help='subset of settings (default: full grid)')
    p.add_argument('--methods', nargs='*', default=None, help='subset of methods (default: full grid)')
    p.add_argument('--sms-lambda', type=float, default=0.01, help='SmS temperature lambda, m')
    p.add_argument('--ros', action='store_true', help='run every episode through the real nodes over DDS')
    p.add_argument('--out', default='out/eval', help='directory for results.json and results.md')
    p.set_defaults(func=run)


def _grid(args):
    from rev_ros.evaluation import METHODS, SETTINGS, default_grid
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


def run(args) -> int:
    """Run the evaluation and write out/eval/results.{json,md}."""
    from rev_ros import evaluation
    from rev_ros.paths import checkpoint_path
    checkpoint = Path(args.checkpoint) if args.checkpoint else checkpoint_path(args.task)
    seeds = list(range(args.seed0, args.seed0 + args.episodes))
    grid = _grid(args)
    start = time.perf_counter()
    if args.ros:
        from rev_ros.ros_evaluation import run_through_nodes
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
