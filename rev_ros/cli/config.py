"""`rev config dump`: write every generated config file from the config dataclasses.

  rev config dump           rewrite config/nodes/*.yaml, config/models/rev.yaml, ik_solver.yaml,
                            motion_limits.yaml, sim.yaml, piper.yaml and the parameter tables of
                            docs/NODES.md from the dataclasses' defaults and docstrings
  rev config dump --check   write nothing; exit 1 naming each file that differs
"""
from pathlib import Path


def add_parser(sub):
    """Register `rev config` and its sub-command `dump`."""
    import argparse
    p = sub.add_parser('config', help='generate the config YAMLs and the parameter reference from the dataclasses',
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    csub = p.add_subparsers(dest='config_command', required=True)
    dump = csub.add_parser('dump', help='write every generated config file (or --check them)',
                           description='Write each config YAML and the parameter tables of docs/NODES.md from '
                                       'the config dataclasses; files already up to date are left alone.')
    dump.add_argument('--check', action='store_true', help='write nothing; exit 1 naming the files that differ')
    dump.add_argument('--root', type=Path, default=None,
                      help='project root holding config/ and docs/ (default: this checkout or install)')
    dump.set_defaults(func=run_dump)


def stale_files(root: Path, files: dict) -> list:
    """Paths (under `root`) whose bytes differ from the generated text, missing ones included."""
    return [path for path, text in files.items()
            if not (root / path).is_file() or (root / path).read_bytes() != text.encode('utf-8')]


def run_dump(args) -> int:
    """Write (or with --check compare) every generated file; returns the exit code."""
    from rev_ros.cli.config_files import NODES_DOC, generated_files
    from rev_ros.paths import share_dir
    root = Path(args.root) if args.root else share_dir()
    files = generated_files(root)
    if NODES_DOC not in files:
        print(f'{NODES_DOC} not found under {root}: its parameter tables are skipped')
    stale = stale_files(root, files)
    if args.check:
        for path in stale:
            print(f'differs from its dataclass: {path}')
        if stale:
            print('run `rev config dump` and commit what it writes')
            return 1
        print(f'{len(files)} generated files are up to date')
        return 0
    for path in stale:
        (root / path).parent.mkdir(parents=True, exist_ok=True)
        (root / path).write_bytes(files[path].encode('utf-8'))
        print(f'wrote {path}')
    print(f'{len(files) - len(stale)} of {len(files)} generated files were already up to date')
    return 0
