"""`rev` entry point: one sub-command per module in rev_ros.cli.

Each sub-command module exposes `add_parser(subparsers)` that registers its parser and sets
`func` to a callable taking the parsed namespace and returning an exit code.
"""
import argparse
import importlib
import os
import sys

SUBCOMMANDS = ('info', 'demo', 'record_demos', 'train', 'eval', 'report', 'bench', 'bags', 'config')


def build_parser() -> argparse.ArgumentParser:
    """The full `rev` parser, with every sub-command that imports cleanly."""
    parser = argparse.ArgumentParser(prog='rev', description='ReV-ROS: steerable diffusion policy for the PiPER arm')
    sub = parser.add_subparsers(dest='command', required=True)
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f'rev_ros.cli.{name}')
        except ModuleNotFoundError as err:
            if err.name == f'rev_ros.cli.{name}':
                continue  # sub-command not built yet
            raise
        module.add_parser(sub)
    return parser


def main(argv=None) -> int:
    """Parse argv and run the chosen sub-command. DDS traffic of every sub-command (the demo, the
    node benchmarks, `rev eval --ros`) stays on this machine unless the user set
    ROS_AUTOMATIC_DISCOVERY_RANGE."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == '__main__':
    sys.exit(main())
