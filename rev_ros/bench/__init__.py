"""Benchmarks run by `rev bench <name>`; each module has add_arguments(parser) and run(args) -> int.

Every benchmark prints its figures and writes them as JSON to --out.
"""
