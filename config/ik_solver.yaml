# Damped-least-squares IK settings (mirrors rev_ros.arm.ik_solver.IkConfig field for field;
# load with rev_ros.arm.ik_solver.load_ik_config()).
position_weight: 1.0
orientation_weight: 0.2
fallback_orientation_weight: 0.02
damping_min: 1.0e-4
damping_max: 0.05
singular_threshold: 0.02
damping_error_scale: 0.01
max_iterations: 50
fallback_iterations: 20
position_tolerance_m: 1.0e-4
rotation_tolerance_rad: 1.0e-3
reach_position_m: 1.0e-3
reach_rotation_rad: 0.0175
step_limit_rad: 0.2
limit_gain: 0.05
joint_limit_margin_rad: 0.01
stall_iterations: 5
