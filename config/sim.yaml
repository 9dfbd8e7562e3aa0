# PyBullet world of the simulated PiPER (mirrors sim_bridge.sim_config.SimConfig).
physics_hz: 240.0
solver_iterations: 200
gravity: -9.81
urdf: robots/piper.urdf
home_q: [0.0, 1.2, -1.2, 0.0, 1.1, 0.0]
home_gripper_m: 0.08
pad_friction: 1.0
object_friction: 1.0
table_friction: 0.5
grip_force_n: 20.0
finger_max_velocity: 0.05
camera:
  width: 128
  height: 128
  fov_deg: 56.0
  eye: [0.60, 0.0, 0.85]
  target: [0.12, 0.0, 0.0]
  up: [-1.0, 0.0, 0.0]
  near: 0.05
  far: 2.5
  frame_id: camera_color_optical_frame
