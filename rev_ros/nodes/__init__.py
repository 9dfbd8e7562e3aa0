"""ROS 2 nodes: thin adapters between topics and the rclpy-free objects of the project."""
