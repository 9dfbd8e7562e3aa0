"""The `rev` command line: demo, record-demos, train, eval, bench, info."""
