"""The PiPER control stack shared by `ik_node` and the in-process rollout.

robot (URDF facts and limits) -> kinematics (Pinocchio FK/Jacobians) -> ik_solver (damped
least squares) -> motion (Ruckig joint trajectories) -> servo (ArmServo: targets in, safe
joint commands out). No rclpy, no pybullet.
"""
