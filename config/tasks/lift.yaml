# Pick a 4 cm cube and lift it; success: cube centre >= lift_height_m above the table at the end.
name: lift
kind: lift
N: 121          # (N1 - 1) * (N2 - 1) + 1
N1: 16
N2: 9
dt: 0.03333333333333333
max_episode_s: 6.0
object_size_m: 0.04
object_mass_kg: 0.1
object_radius_m: [0.2, 0.3]
object_angle_deg: [-30.0, 30.0]
object_yaw_deg: [-45.0, 45.0]
goal_radius_m: 0.06
goal_distance_m: [0.12, 0.2]
goal_region_radius_m: [0.18, 0.34]
lift_height_m: 0.1
gripper_open_min_m: 0.05
via: false
via_sigma_m: [0.03, 0.03, 0.02]
via_lift_m: 0.08
via_min_height_m: 0.05
via_max_reach_m: 0.5
via_success_radius_m: 0.05
grasp_yaw: tangential   # the expert grasps tangentially whatever the cube yaw (see sim_bridge/tasks.py)
