"""rev_runtime: how the project's processes run their rclpy nodes.

The executor every process spins and a cross-thread wake-up that works with it (`executors`),
subscriptions read by a periodic loop instead of a callback per message (`polled`), and a
bounded, diagnosable shutdown (`stop_watch`). It sits above the wire layer (rev_msgs_py, which
stays free of executors and spinning) and below everything else, so sim_bridge's node uses it
as well as the nodes of rev_ros (test_package_layout.py holds the rules).
"""
