"""`rev eval`: the argument parser; the evaluation itself is `rev_ros.evaluation.runner`."""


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


def run(args) -> int:
    """Run the evaluation and write out/eval/results.{json,md}."""
    from rev_ros.evaluation.runner import evaluate
    return evaluate(args)
