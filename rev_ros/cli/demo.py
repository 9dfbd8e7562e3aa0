"""`rev demo`: the README's main job.

Until the closed-loop demo lands this prints the stack check of `rev info`.
"""
from rev_ros.cli import info


def add_parser(sub):
    """Register `rev demo`."""
    p = sub.add_parser('demo', help='run the closed-loop demo in simulation')
    p.set_defaults(func=info.run)
