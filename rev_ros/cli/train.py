"""`rev train`: train a ReV checkpoint from demonstration bags.

Reads every bag under --bags (unreadable ones are skipped with a warning naming each), converts
them to rev_core Demonstrations, takes N1/N2/dt from config/tasks/<task>.yaml, trains with
rev_core (safetensors + JSON config + normaliser in --out) and writes train_info.json and
TRAINING.md next to the checkpoint.
"""
import dataclasses
import json
import shlex
import sys
import time
from pathlib import Path

INFO_FILE = 'train_info.json'
REPORT_FILE = 'TRAINING.md'


def add_parser(sub):
    """Register `rev train`."""
    p = sub.add_parser('train', help='train a ReV checkpoint from demonstration bags', description=__doc__)
    p.add_argument('--task', required=True, help='task name; N1/N2/dt come from config/tasks/<task>.yaml')
    p.add_argument('--bags', required=True, help='folder of episode bags')
    p.add_argument('--out', required=True, help='checkpoint directory')
    p.add_argument('--config', default=None, help='model YAML (default config/models/rev.yaml)')
    p.add_argument('--config-overrides', default=None, help='smaller YAML deep-merged over --config')
    p.add_argument('--steps', type=int, default=None, help='optimiser steps (overrides the YAML)')
    p.add_argument('--resume', action='store_true', help='continue the run in --out')
    p.add_argument('--stop-after', type=int, default=None, metavar='STEP',
                   help='end the run after step STEP is saved (and evaluated); --resume continues it')
    p.add_argument('--seed', type=int, default=None, help='training seed (overrides the YAML)')
    p.add_argument('--threads', type=int, default=None,
                   help='torch threads (overrides train.num_threads; 2 when the run has the machine alone)')
    p.add_argument('--include-failed', action='store_true', help='also train on failed episodes')
    p.add_argument('--method', default='rev', choices=('rev', 'dp_concat'),
                   help='rev (default) or the dp_concat baseline (same bags, encoder and data recipe)')
    p.add_argument('--eval-every', type=int, default=0,
                   help='every K steps, evaluate the EMA weights on held-out episodes in-process '
                        '(plain setting, seeds from 10000) and keep the best by success rate in OUT/best')
    p.add_argument('--eval-episodes', type=int, default=5, help='episodes per --eval-every evaluation')
    p.add_argument('--recover', action='store_true',
                   help='also use bags without metadata.yaml or with an unclosed .mcap (killed recorder)')
    add_bag_arguments(p)
    p.set_defaults(func=run)


def add_bag_arguments(p) -> None:
    """The options that say how bags are read: profile and session splitting (train, bags inspect)."""
    p.add_argument('--bag-profile', default=None, metavar='NAME|FILE',
                   help='bag profile (config/bags/<NAME>.yaml or a YAML path); default: the shipped '
                        'profile each bag matches')
    p.add_argument('--split-topic', default=None, metavar='TOPIC',
                   help='episode-marker topic (std_msgs/Bool or Empty) that cuts session bags; default: '
                        "the profile's marker topic")
    p.add_argument('--split-gripper', action='store_true',
                   help='cut session bags after each close-open cycle of the gripper')
    p.add_argument('--split-gap', type=float, default=None, metavar='S',
                   help='cut session bags where the arm is idle for at least S seconds')


def bag_reading(args) -> tuple:
    """(profile or None, SplitRule) from the options of `add_bag_arguments`; ValueError when bad."""
    from rev_ros.bags.profiles import load_profile
    from rev_ros.bags.split import SplitRule
    if args.split_gap is not None and args.split_gap <= 0:
        raise ValueError('--split-gap must be > 0 s')
    profile = load_profile(args.bag_profile) if args.bag_profile else None
    return profile, SplitRule(gripper_cycle=args.split_gripper, gap_s=args.split_gap, marker_topic=args.split_topic)


def build_config(args, task):
    """RevConfig from the YAML (or the checkpoint when resuming), the task lengths and overrides."""
    from rev_core import checkpoint as ck
    from rev_core.config import RevConfig, TrajectoryConfig
    from rev_ros.paths import config_path
    if args.resume:
        cfg = ck.load_config(args.out)
    else:
        path = Path(args.config) if args.config else config_path('models', 'rev.yaml')
        cfg = RevConfig.from_yaml(path, args.config_overrides) if path.is_file() else RevConfig()
        if not path.is_file():
            print(f'note: {path} not found; using the RevConfig defaults')
    cfg.trajectory = TrajectoryConfig(n1=task.N1, n2=task.N2, dt=task.dt)
    if cfg.trajectory.n != task.N:
        raise ValueError(f'task {task.name}: N={task.N} but (N1-1)*(N2-1)+1 = {cfg.trajectory.n}')
    changes = {k: v for k, v in (('steps', args.steps), ('seed', args.seed),
                                 ('num_threads', getattr(args, 'threads', None))) if v is not None}
    cfg.train = dataclasses.replace(cfg.train, **changes)
    return cfg


def _command() -> str:
    """The command line as typed (`rev train ...`; argv[0] may also be `python -m rev_ros.cli.main`)."""
    return 'rev ' + shlex.join(sys.argv[1:])


def write_report(out: Path, info: dict) -> None:
    """train_info.json (runs appended on resume) and a human-readable TRAINING.md."""
    path = out / INFO_FILE
    runs = json.loads(path.read_text()).get('runs', []) if path.is_file() else []
    runs.append(info)
    path.write_text(json.dumps({'runs': runs}, indent=2))
    lines = ['# Training record', '']
    for i, run_info in enumerate(runs, 1):
        s = run_info['summary']
        lines += [f'## Run {i}{" (resumed)" if run_info["resume"] else ""}', '',
                  f'- command: `{run_info["command"]}`', f'- task: {run_info["task"]} '
                  f'(N={run_info["N"]}, N1={run_info["N1"]}, N2={run_info["N2"]})',
                  f'- seed: {run_info["seed"]}, encoder: {run_info.get("encoder", "rgb")}',
                  f'- demonstrations: {run_info["num_demos"]} '
                  f'from {run_info["bags_dir"]} ({len(run_info["skipped"])} bag(s) skipped)',
                  f'- steps: {s["steps"]} ({s["trained_steps"]} in this run'
                  f'{", stopped at step " + str(s["stopped_at"]) if s.get("stopped_at") else ""}), '
                  f'batch {run_info["batch_size"]}',
                  f'- loss: first {_loss(s["first"])}, last {_loss(s["last"])}',
                  f'- wall time: {run_info["wall_s"]:.1f} s ({s["samples_per_s"]:.0f} samples/s)',
                  *_eval_lines(s), '']
        lines += [f'  - skipped {bag}: {why}' for bag, why in run_info['skipped'].items()]
    (out / REPORT_FILE).write_text('\n'.join(lines) + '\n')


EVAL_SEED0 = 10000  # held-out seeds, as `rev eval`


def held_out_evaluator(task: str, episodes: int, method: str = 'rev'):
    """checkpoint dir -> plain-setting (no referring point) success rate of `method` ('rev' or
    'dp_concat') on seeds 10000 .. 10000 + episodes - 1, in-process (the path `rev eval` runs)."""
    from rev_core.methods import load_method
    from rev_ros.arm.kinematics import PiperKinematics
    from rev_ros.arm.servo import ArmServo, ServoConfig
    from rev_ros.rollout.inprocess import run_episode
    from rev_ros.rollout.policy_controller import PolicyController
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    kin = PiperKinematics()

    def evaluate(checkpoint) -> float:
        world, wins = SimWorld(load_task(task)), 0
        try:  # a failing evaluation counts as 0% and never ends the training run
            policy = load_method(checkpoint, method)
            for seed in range(EVAL_SEED0, EVAL_SEED0 + episodes):
                servo = ArmServo(ServoConfig(rate_hz=world.sim.physics_hz), kin)
                wins += run_episode(world, PolicyController(policy), servo, seed).task_success
        except Exception as err:  # noqa: BLE001
            print(f'warning: held-out evaluation failed: {err!r}')
            return 0.0
        finally:
            world.close()
        return wins / max(1, episodes)
    return evaluate


def _eval_lines(summary: dict) -> list:
    """TRAINING.md lines of the --eval-every evaluations (none without them)."""
    evals = summary.get('evaluations') or []
    if not evals:
        return []
    best = summary['best']
    return [f'- held-out evaluations (plain, seeds from {EVAL_SEED0}): '
            + ', '.join(f'step {e["step"]}: {100 * e["success_rate"]:.0f}%' for e in evals),
            f'- best by success rate: step {best["step"]} ({100 * best["success_rate"]:.0f}%), kept in best/']


def _loss(record) -> str:
    from rev_core.model import LOSS_TOTAL
    return 'n/a' if not record else f'{record[LOSS_TOTAL]:.4f} (step {record["step"]})'


def run(args) -> int:
    """Entry of `rev train`; 0 on success, 2 for unusable input."""
    from rev_core.train import train
    from rev_ros.bags.demonstrations import demonstrations_from_bags
    from sim_bridge.tasks import load_task
    out = Path(args.out)
    if not args.resume and (out / 'train_state.json').exists():
        print(f'rev train: {out} already holds a checkpoint; pass --resume or choose another --out')
        return 2
    try:
        task = load_task(args.task)
        cfg = build_config(args, task)
        profile, rule = bag_reading(args)
        demos, used, skipped = demonstrations_from_bags(args.bags, args.task, args.include_failed,
                                                        recover=args.recover, labels=cfg.labels,
                                                        profile=profile, rule=rule)
    except (FileNotFoundError, ValueError) as err:
        print(f'rev train: {err}')
        return 2
    if not demos:
        print(f'rev train: no usable demonstrations under {args.bags}')
        return 2
    if args.stop_after is not None and not 0 < args.stop_after < cfg.train.steps:
        print(f'rev train: --stop-after {args.stop_after} must be between 0 and the {cfg.train.steps} steps')
        return 2
    print(f'{len(demos)} demonstration(s) from {len(set(used))} bag(s); {len(skipped)} bag(s) skipped')
    print(f'training {args.task} on {len(demos)} demonstration(s) ({cfg.labels} action labels), '
          f'{cfg.train.steps} steps, seed {cfg.train.seed}')
    t0 = time.perf_counter()
    evaluate = held_out_evaluator(args.task, args.eval_episodes, args.method) if args.eval_every > 0 else None
    summary = train(demos, cfg, out, resume=args.resume, progress=True, method=args.method,
                    evaluate=evaluate, eval_every=args.eval_every, stop_after=args.stop_after)
    wall = time.perf_counter() - t0
    write_report(out, {
        'command': _command(), 'method': args.method, 'task': args.task, 'N': task.N, 'N1': task.N1, 'N2': task.N2,
        'seed': cfg.train.seed, 'encoder': cfg.encoder.type, 'batch_size': cfg.train.batch_size,
        'resume': bool(args.resume),
        'bags_dir': str(args.bags), 'num_demos': len(demos), 'bags': used, 'skipped': skipped,
        'wall_s': wall, 'finished_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()), 'summary': summary})
    print(f'checkpoint in {out} (first loss {_loss(summary["first"])}, last {_loss(summary["last"])}, {wall:.1f} s)')
    return 0
