"""rev_core."""
