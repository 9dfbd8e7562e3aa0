# Limits of the commanded joint stream (mirrors rev_ros.arm.motion.MotionLimits field for field).
# Velocities stay below the URDF limits (3.14 3.40 3.14 3.92 3.92 3.92 rad/s) for a calm,
# realistic arm; 6 rad/s^2 and 60 rad/s^3 reach full speed in about 0.35 s without jolts.
max_velocity: [1.5, 1.5, 1.5, 2.0, 2.0, 2.5]        # rad/s, joint1..joint6
max_acceleration: [6.0, 6.0, 6.0, 6.0, 6.0, 6.0]    # rad/s^2
max_jerk: [60.0, 60.0, 60.0, 60.0, 60.0, 60.0]      # rad/s^3
position_margin: 0.01                               # rad kept free inside each joint limit
