"""ReV-ROS nodes, kinematics, motion generation and the `rev` command line.

Importing this package does not import rclpy; only `rev_ros.nodes.*` do.
"""
