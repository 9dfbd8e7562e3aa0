"""`rev eval`: the argument parser; the evaluation itself is `rev_ros.evaluation.runner`."""
import os



def add_parser(sub):
    """Register `rev eval`."""
    p = sub.add_parser('eval', help='evaluate a checkpoint: RePR, SuR, SmS per setting and method')
    p.add_argument('--task', default='pick_place')
    p.add_argument('--checkpoint', default='', help='checkpoint directory (default: the bundled one)')
    p.add_argument('--episodes', type=int, default=100, help='episodes (held-out seeds) per setting and method')
    p.add_argument('--seed0', type=int, default=10_000, help='first held-out seed (training uses 0..)')
    p.add_argument('--settings', nargs='*', default=None, help='subset of settings (default: full grid)')
    p.add_argument('--methods', nargs='*', default=None, help='subset of methods (default: full grid)')
    p.add_argument('--sms-lambda', type=float, default=0.01, help='SmS temperature lambda, m')
    p.add_argument('--ros', action='store_true', help='run every episode through the real nodes over DDS')
    p.add_argument('--sim-param', action='append', default=[], metavar='NAME:=VALUE',
                   help='with --ros: a sim_bridge_node parameter, repeatable (e.g. camera_width:=640)')
    p.add_argument('--policy-param', action='append', default=[], metavar='NAME:=VALUE',
                   help='with --ros: a policy_node parameter, repeatable (e.g. image_transport:=compressed)')
    p.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                   help='worker processes for the in-process episodes (default: the number of cores)')
    p.add_argument('--dp-checkpoint', default='',
                   help='dp_concat checkpoint for dp_concat and guided '
                        '(default: checkpoints/<task>_dp_concat if present)')
    p.add_argument('--guidance-scale', type=float, default=0.5, help='guided: guidance step size (0..1)')
    p.add_argument('--ddim-steps', type=int, default=None,
                   help="DDIM steps of every method's sampler, in-process (default: the checkpoint's)")
    p.add_argument('--repeats', type=int, default=1,
                   help='runs per seed with different sampler noise (for the rev report trajectory figure)')
    p.add_argument('--out', default='out/eval', help='directory for results.json and results.md')
    p.add_argument('--resume', action='store_true',
                   help='continue an interrupted run of the same evaluation in --out from its journal '
                        '(episodes.jsonl), running only the episodes it lacks')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the evaluation and write out/eval/results.{json,md}."""
    from rev_ros.evaluation.runner import evaluate
    return evaluate(args)
