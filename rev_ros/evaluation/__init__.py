"""`rev eval`: the harness (settings, methods, metrics, tables) and the run through the nodes."""
