"""`rev eval` and `rev report`: the grid (`grid`), the episodes in process (`episodes`) or through
the nodes (`through_nodes`), their outcomes and failure classes (`outcomes`), the journal, and the
tables and figures (`report`); the command itself is `runner`. Summary rows: `rev_core.summary`."""
