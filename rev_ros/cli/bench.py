"""`rev bench <name>`: speed and memory benchmarks (figures printed and written as JSON)."""
import importlib
import pkgutil

import rev_ros.bench


def _benchmarks():
    return sorted(m.name for m in pkgutil.iter_modules(rev_ros.bench.__path__) if not m.name.startswith('_'))


def add_parser(sub):
    """Register `rev bench` with one sub-command per module in rev_ros.bench."""
    p = sub.add_parser('bench', help='run a benchmark and write its figures to a JSON file')
    names = p.add_subparsers(dest='bench', required=True)
    for name in _benchmarks():
        module = importlib.import_module(f'rev_ros.bench.{name}')
        bp = names.add_parser(name, help=(module.__doc__ or '').strip().splitlines()[0] if module.__doc__ else None)
        bp.add_argument('--out', default=f'out/bench/{name}.json', help='JSON file for the figures')
        module.add_arguments(bp)
        bp.set_defaults(func=module.run)
