"""`rev eval` end to end: the grid from the arguments, the episodes (in-process or through the
nodes), the summary rows, and results.json / results.md."""
import json
import shlex
import sys
import time
from pathlib import Path

from rev_core.summary import summarise
from rev_ros.evaluation.episodes import run_in_process
from rev_ros.evaluation.grid import DP_METHODS, METHODS, SETTINGS, default_grid
from rev_ros.evaluation.journal import Journal, JournalMismatch
from rev_ros.evaluation.outcomes import EPSILON_M, FAILURES, outcome_records, save_paths
from rev_ros.evaluation.report import PATHS_FILE, markdown_table


def dp_checkpoint_for(args):
    """--dp-checkpoint, else the bundled checkpoints/<task>_dp_concat when it exists, else None."""
    from rev_ros.paths import checkpoint_path
    if getattr(args, 'dp_checkpoint', ''):
        return Path(args.dp_checkpoint)
    bundled = checkpoint_path(f'{args.task}_dp_concat')
    return bundled if (bundled / 'method.json').is_file() else None


def grid_from_args(args, dp_available: bool = True):
    """(method, setting) pairs asked for on the command line (default: the full grid)."""
    if args.settings is None and args.methods is None:
        return default_grid(dp_available)
    settings = args.settings or list(SETTINGS)
    methods = args.methods or ['rev']
    for name in settings:
        if name not in SETTINGS:
            raise SystemExit(f'rev eval: unknown setting {name!r}; choose from {list(SETTINGS)}')
    for name in methods:
        if name not in METHODS:
            raise SystemExit(f'rev eval: unknown method {name!r}; choose from {list(METHODS)}')
    return [(m, s) for m in methods for s in settings]


def open_journal(args, checkpoint, dp_checkpoint) -> Journal:
    """The episode journal of --out (resumed with --resume; see rev_ros.evaluation.journal)."""
    header = {'task': args.task, 'checkpoint': str(checkpoint),
              'dp_checkpoint': None if dp_checkpoint is None else str(dp_checkpoint),
              'guidance_scale': getattr(args, 'guidance_scale', 0.5), 'ddim_steps': getattr(args, 'ddim_steps', None)}
    journal = Journal(args.out, header, resume=getattr(args, 'resume', False))
    if journal.done:
        print(f'rev eval: resuming: {len(journal.done)} episodes from {journal.path}')
    if journal.set_aside is not None:
        print(f'rev eval: an unfinished run\'s journal was moved to {journal.set_aside} (--resume continues one)')
    return journal


def report_errors(outcomes) -> None:
    """One warning line per kind of episode that raised (they are scored as failures)."""
    errors = [o for o in outcomes if o.failure == 'error']
    if not errors:
        return
    kinds = {}
    for o in errors:
        kinds.setdefault(o.error, []).append(f'{o.method}/{o.setting}/{o.seed}')
    for message, where in kinds.items():
        print(f'rev eval: WARNING: {len(where)} episode(s) raised {message} (first: {where[0]}); '
              f'scored as failures', file=sys.stderr)


def evaluate(args) -> int:
    """Run `rev eval` (args: its namespace), print the table, write results.{json,md}; exit code."""
    from rev_ros.paths import checkpoint_path
    checkpoint = Path(args.checkpoint) if args.checkpoint else checkpoint_path(args.task)
    seeds = list(range(args.seed0, args.seed0 + args.episodes))
    dp_checkpoint = dp_checkpoint_for(args)
    grid = grid_from_args(args, dp_checkpoint is not None)
    if dp_checkpoint is None and any(m in DP_METHODS for m, _ in grid):
        raise SystemExit('rev eval: dp_concat needs --dp-checkpoint (train one with `rev train --method dp_concat`)')
    if not args.ros and (getattr(args, 'sim_param', None) or getattr(args, 'policy_param', None)):
        raise SystemExit('rev eval: --sim-param and --policy-param need --ros (they are node parameters)')
    workers = max(1, int(getattr(args, 'workers', 1) or 1))
    start, journal = time.perf_counter(), None
    from rev_core.checkpoint import CheckpointError
    from rev_core.policy import RevPolicy
    try:
        RevPolicy.from_checkpoint(checkpoint)  # fail before any progress output
        if args.ros:
            from rev_ros.evaluation.through_nodes import node_overrides, run_through_nodes
            extra = node_overrides(getattr(args, 'sim_param', ()), getattr(args, 'policy_param', ()))
            outcomes = run_through_nodes(args.task, checkpoint, seeds, grid, dp_checkpoint=dp_checkpoint,
                                         extra_args=extra)
        else:
            journal = open_journal(args, checkpoint, dp_checkpoint)
            try:
                outcomes = run_in_process(args.task, checkpoint, seeds, grid, workers=workers,
                                          dp_checkpoint=dp_checkpoint,
                                          guidance_scale=getattr(args, 'guidance_scale', 0.5),
                                          repeats=getattr(args, 'repeats', 1),
                                          ddim_steps=getattr(args, 'ddim_steps', None), journal=journal)
            except KeyboardInterrupt:
                journal.close()
                print(f'\nrev eval: interrupted; {len(journal.done)} finished episodes are kept in {journal.path} '
                      f'(continue with the same command and --resume)', file=sys.stderr)
                return 130
    except CheckpointError as err:  # one clear line, no traceback
        print(f'rev eval: unusable checkpoint: {err}', file=sys.stderr)
        return 1
    except JournalMismatch as err:
        print(f'rev eval: {err}', file=sys.stderr)
        return 2
    report_errors(outcomes)
    rows = summarise(outcomes, args.sms_lambda, EPSILON_M, FAILURES)
    table = markdown_table(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {'task': args.task, 'checkpoint': str(checkpoint), 'seeds': seeds,
            'path': 'ros' if args.ros else 'in-process',
            'sms_lambda_m': args.sms_lambda, 'epsilon_m': EPSILON_M,
            'wall_s': round(time.perf_counter() - start, 1), 'workers': workers,
            'repeats': getattr(args, 'repeats', 1),
            'dp_checkpoint': None if dp_checkpoint is None else str(dp_checkpoint),
            'guided_on': ('dp_concat checkpoint' if dp_checkpoint is not None
                          else 'ReV checkpoint (GDH, point withheld)'),
            'guidance_scale': getattr(args, 'guidance_scale', 0.5), 'paths_file': PATHS_FILE,
            'ddim_steps': getattr(args, 'ddim_steps', None),
            'errors': sum(o.failure == 'error' for o in outcomes),
            'command': 'rev ' + shlex.join(sys.argv[1:])}
    (out / 'results.json').write_text(json.dumps({'meta': meta, 'rows': rows,
                                                  'episodes': outcome_records(outcomes)}, indent=2))
    save_paths(out / PATHS_FILE, outcomes)
    if journal is not None:
        journal.close(remove=True)  # everything is in results.json now
    header = (f'Checkpoint `{checkpoint}`, task `{args.task}`, seeds {seeds[0]}..{seeds[-1]} '
              f'({len(seeds)} episodes per row), {meta["path"]} path, SmS lambda {args.sms_lambda} m.\n\n')
    (out / 'results.md').write_text(header + table + '\n')
    print(header + table)
    print(f'\nwritten: {out / "results.json"}, {out / "results.md"}, {out / PATHS_FILE} ({meta["wall_s"]} s)')
    return 0
