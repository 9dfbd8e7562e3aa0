"""rev_msgs_py."""
