"""ReV policy: closed-loop step latency, model size and training throughput (CPU).

Figures: wall and thread-CPU time of one `RevPolicy.step` (observation encoding + GDH +
LDH at the chosen DDIM step count, batch 1; TPP only on the first step after a referring
point, reported separately) as median / p99 in ms, per-stage medians, parameter count and
float32 size, and training samples/s on synthetic arc demonstrations (128x128 images, as the
simulator records; 'rgb' checkpoints only). Steps observe one rendered pick_place frame (rgb +
depth), so a points checkpoint builds its cloud from a real depth image every step. Without
--checkpoint a freshly initialised default-config model is used.
The policy runs its networks as TorchScript traces (`rev_core.traced`, the shipped default);
`latency_eager` is the same checkpoint and steps with `trace=False`, measured in the same run.
Targets: median < 25 ms, p99 < 50 ms. Use --threads 2 to compare two intra-op threads.
`reaction`: step start -> the plan through a new point (`on_anchors`, what policy_node publishes
on rev/anchors) with the gripper guard's unsteered plan batched with the plan (the default) and
sampled before it, alternating on the same machine.

`--points-overrides YAML` (e.g. config/models/pick_place_points.yaml) also times what the
point-cloud path adds: a fresh model of the same config with that override merged (encoder.type
points; the heads are the same size, their weights do not change the cost) and the policy
under test run in alternating rounds in this one process, so both see the same machine; the
figures are the two step medians and the median over rounds of their paired difference (target:
at most +3 ms, the points step under 25 ms). The points model's heads are untrained: it times the path, not a policy.
"""
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

TARGET_MEDIAN_MS, TARGET_P99_MS = 25.0, 50.0
TARGET_POINTS_ADDED_MS = 3.0


def add_arguments(parser) -> None:
    """Options of `rev bench policy`."""
    parser.add_argument('--checkpoint', default=None,
                        help='checkpoint dir (default: a fresh model of the default config)')
    parser.add_argument('--config', default=None,
                        help='model YAML without --checkpoint (default config/models/rev.yaml)')
    parser.add_argument('--steps', type=int, default=150, help='closed-loop steps timed')
    parser.add_argument('--ddim-steps', type=int, default=None, help='DDIM steps (default: the config)')
    parser.add_argument('--threads', type=int, default=1,
                        help='torch threads (1 = the RevPolicy default; 2 suffers badly on a busy 2-core box)')
    parser.add_argument('--no-eager', action='store_true', help='skip the eager comparison')
    parser.add_argument('--train-steps', type=int, default=20,
                        help='training steps timed (0 skips)')
    parser.add_argument('--demos', type=int, default=20,
                        help='synthetic demonstrations for the training figure')
    parser.add_argument('--points-overrides', default=None, metavar='YAML',
                        help='also time a fresh model with this config override merged (e.g. '
                             'config/models/pick_place_points.yaml) against the policy, alternating rounds')
    parser.add_argument('--reaction-points', type=int, default=40,
                        help='new points timed for the reaction (step start -> anchors), gripper guard '
                             'batched and sequential (0 skips)')
    parser.add_argument('--rounds', type=int, default=10,
                        help='alternating rounds of --points-overrides (each times --steps / rounds steps)')


def _stats(ms) -> dict:
    ms = np.asarray(ms, dtype=float)
    return {'median_ms': float(np.median(ms)), 'p99_ms': float(np.percentile(ms, 99)),
            'max_ms': float(ms.max()), 'n': int(ms.size)}


def _fresh(config_path):
    from rev_core.config import RevConfig
    from rev_core.dataset import TrainingSet
    from rev_core.model import RevModel
    from rev_core.synthetic import make_demos
    from rev_ros.paths import config_path as shared_config
    path = Path(config_path) if config_path else shared_config('models', 'rev.yaml')
    cfg = RevConfig.from_yaml(path) if Path(path).is_file() else RevConfig()
    # the normaliser holds action statistics only: the synthetic arcs have no depth for a
    # points encoder, so their training set is built as for an rgb one
    rgb_cfg = dataclasses.replace(cfg, encoder=dataclasses.replace(cfg.encoder, type='rgb'))
    norm = TrainingSet(make_demos(2, image_size=32), rgb_cfg).normalizer
    torch.manual_seed(0)
    return RevModel(cfg).eval(), cfg, norm


def sim_frame():
    """(rgb (128, 128, 3) uint8, DepthFrame) of the pick_place scene of seed 10000, as the camera
    renders it: the points encoder's cost depends on what the crop keeps, so both encoders are
    timed on a real frame."""
    from rev_core.pointcloud import DepthFrame
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    world = SimWorld(load_task('pick_place'))
    try:
        world.reset(10000)
        rgb, depth = world.render()
        return rgb, DepthFrame(depth, world.camera.k.copy(), world.camera.base_T_camera.copy())
    finally:
        world.close()


def bench_latency(policy, steps: int) -> dict:
    """Time `steps` closed-loop steps over repeated episodes with a referring point."""
    from rev_core.policy import Observation
    from rev_core.synthetic import make_demo
    demo = make_demo(np.random.default_rng(0), image_size=128)
    rgb, depth = sim_frame()
    wall, cpu, first, stages = [], [], [], {}
    # as policy_node does at start-up: without it the first step with a point traced TPP and the
    # guard's GDH batch of two inside the timed loop (the worst TPP steps)
    policy.warm_up(Observation(rgb, demo.tcp[0], 0.0, depth=depth))
    for _ in range(2):  # warm-up
        policy.reset(demo.tcp[0], demo.gripper[0])
        policy.step(Observation(rgb, demo.tcp[0], 0.0, depth=depth))
    while len(wall) < steps:
        policy.reset(demo.tcp[0], demo.gripper[0])
        policy.set_referring_point(None)
        policy.set_referring_point([0.32, 0.02, 0.28])
        n = 0
        while not policy.done and len(wall) < steps:
            h = policy.history[-1]
            obs = Observation(rgb, h[:7], h[7], depth=depth)
            c0, t0 = time.thread_time(), time.perf_counter()
            seg = policy.step(obs)
            dt, dc = 1e3 * (time.perf_counter() - t0), 1e3 * (time.thread_time() - c0)
            (first if 'tpp_ms' in seg.timings else wall).append(dt)
            if 'tpp_ms' not in seg.timings:
                cpu.append(dc)
                for key, value in seg.timings.items():
                    stages.setdefault(key, []).append(value)
            n += 1
    return {'step': _stats(wall), 'step_cpu': _stats(cpu), 'step_with_tpp': _stats(first),
            'stages_median_ms': {k: float(np.median(v)) for k, v in stages.items()}}


def bench_reaction(policy, points: int) -> dict:
    """The reaction to a new point in process: from the step's start to `on_anchors` (the
    plan through the point, what policy_node publishes on rev/anchors), over `points` new points
    after 0-5 plain steps, with the gripper guard's two GDH samples batched (the default) and
    one after the other, alternating point by point on the same machine. Also how often the
    guard moved a slot (the batched plan was sampled again)."""
    from rev_core.policy import Observation
    from rev_core.synthetic import make_demo
    demo = make_demo(np.random.default_rng(0), image_size=128)
    rgb, depth = sim_frame()
    rng = np.random.default_rng(1)
    times, seen = {True: [], False: []}, []
    policy.on_anchors = lambda anchors, ks: seen.append(time.perf_counter())
    try:
        for n in range(points + 2):  # 2 warm-up points (the batch's traces)
            point = rng.uniform([0.15, -0.2, 0.05], [0.4, 0.2, 0.35])
            if n == 2:
                resamples = policy.guard_resamples
            for batched in (True, False):
                policy.batched_guard = batched
                policy.reset(demo.tcp[0], demo.gripper[0])
                policy.set_referring_point(None)
                for _ in range(n % 6):
                    h = policy.history[-1]
                    policy.step(Observation(rgb, h[:7], h[7], depth=depth))
                policy.set_referring_point(point)
                h = policy.history[-1]
                t0 = time.perf_counter()
                policy.step(Observation(rgb, h[:7], h[7], depth=depth))
                if n >= 2:
                    times[batched].append(1e3 * (seen[-1] - t0))
    finally:
        policy.on_anchors, policy.batched_guard = None, True
    return {'batched': _stats(times[True]), 'sequential': _stats(times[False]),
            'guard_resamples': policy.guard_resamples - resamples, 'points': points,
            'gripper_guard': policy.gripper_guard}


def bench_points_overhead(policy, overrides_path, steps: int, rounds: int) -> dict:
    """Step medians of `policy` and of a fresh model of its config with `overrides_path` merged
    (the point-cloud path), timed in alternating rounds; added_ms = points - policy."""
    from rev_core.model import RevModel
    from rev_core.policy import RevPolicy
    cfg = policy.cfg.with_overrides(overrides_path)
    torch.manual_seed(0)
    other = RevPolicy(RevModel(cfg).eval(), cfg, policy.norm, ddim_steps=policy.ddim_steps,
                      num_threads=torch.get_num_threads())
    per_round = max(1, steps // max(1, rounds))
    bench_latency(other, min(per_round, 20))  # warm-up: the traced graphs settle over their first runs
    runs = {'policy': [], 'points': []}
    for _ in range(max(1, rounds)):
        for name, pol in (('policy', policy), ('points', other)):
            runs[name].append(bench_latency(pol, per_round))
    out = {'overrides': str(overrides_path), 'encoder': {'policy': policy.cfg.encoder.type, 'points': cfg.encoder.type},
           'rounds': len(runs['policy']), 'steps_per_round': per_round}
    for name, rs in runs.items():
        out[name] = {'step_median_ms': float(np.median([r['step']['median_ms'] for r in rs])),
                     'round_medians_ms': [r['step']['median_ms'] for r in rs],
                     'stages_median_ms': {k: float(np.median([r['stages_median_ms'][k] for r in rs]))
                                          for k in rs[0]['stages_median_ms']}}
    paired = [b['step']['median_ms'] - a['step']['median_ms'] for a, b in zip(runs['policy'], runs['points'])]
    out['added_ms_per_round'] = paired
    out['added_ms'] = float(np.median(paired))  # paired rounds: the machine's drift cancels
    out['meets_targets'] = (out['added_ms'] <= TARGET_POINTS_ADDED_MS
                            and out['points']['step_median_ms'] < TARGET_MEDIAN_MS)
    return out


def bench_training(cfg, steps: int, demos: int) -> dict:
    """Training samples/s (sampling + forward + backward + AdamW + EMA) on synthetic demos."""
    from rev_core.dataset import TrainingSet
    from rev_core.model import LOSS_TOTAL, RevModel
    from rev_core.synthetic import make_demos
    from rev_core.train import Ema, make_optimizer
    t0 = time.perf_counter()
    data = TrainingSet(make_demos(demos, image_size=128, steps=140), cfg)
    prep_s = time.perf_counter() - t0
    model = RevModel(cfg).train()
    ema, opt, rng = Ema(model, cfg.train.ema_decay), make_optimizer(model, cfg), np.random.default_rng(0)
    times = []
    for _ in range(steps + 2):
        t = time.perf_counter()
        loss = model.compute_loss(data.sample_batch(rng, cfg.train.batch_size))[LOSS_TOTAL]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        ema.update(model)
        times.append(time.perf_counter() - t)
    step_s = float(np.median(times[2:]))
    return {'batch_size': cfg.train.batch_size, 'step_median_s': step_s,
            'samples_per_s': cfg.train.batch_size / step_s, 'preprocess_s_per_demo': prep_s / demos}


def run(args) -> int:
    """Entry of `rev bench policy`."""
    from rev_core.policy import RevPolicy
    torch.set_num_threads(args.threads)
    if args.checkpoint:
        from rev_core.checkpoint import CheckpointError
        try:
            policy = RevPolicy.from_checkpoint(args.checkpoint, ddim_steps=args.ddim_steps,
                                               num_threads=args.threads)
        except CheckpointError as err:  # one clear line, no traceback
            print(f'rev bench policy: unusable checkpoint: {err}', file=sys.stderr)
            return 1
    else:
        model, cfg, norm = _fresh(args.config)
        policy = RevPolicy(model, cfg, norm, ddim_steps=args.ddim_steps, num_threads=args.threads)
    cfg = policy.cfg
    params = sum(p.numel() for p in policy.model.parameters())
    figures = {'checkpoint': args.checkpoint, 'threads': args.threads, 'ddim_steps': policy.ddim_steps,
               'n1': cfg.trajectory.n1, 'n2': cfg.trajectory.n2, 'params': int(params),
               'size_mb': params * 4 / 2 ** 20,
               'params_by_part': {name: int(sum(p.numel() for p in getattr(policy.model, name).parameters()))
                                  for name in ('encoder', 'gdh', 'ldh', 'tpp')}}
    figures['latency'] = bench_latency(policy, args.steps)
    if args.reaction_points > 0:
        figures['reaction'] = bench_reaction(policy, args.reaction_points)
    if not args.no_eager:
        policy.trace = False
        figures['latency_eager'] = bench_latency(policy, args.steps)
        policy.trace = True
    if args.train_steps > 0 and cfg.encoder.type == 'rgb':  # synthetic demos have no depth
        torch.set_num_threads(cfg.train.num_threads)
        figures['training'] = bench_training(cfg, args.train_steps, args.demos)
        figures['training']['threads'] = cfg.train.num_threads
    if args.points_overrides:
        figures['points_overhead'] = bench_points_overhead(policy, args.points_overrides, args.steps, args.rounds)
    step = figures['latency']['step']
    figures['meets_targets'] = step['median_ms'] < TARGET_MEDIAN_MS and step['p99_ms'] < TARGET_P99_MS
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=2))
    print(json.dumps(figures, indent=2))
    return 0
