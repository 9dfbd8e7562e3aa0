# PiPER facts shared by every part (mirrors rev_ros/robot.py; test_robot_facts checks they agree).
urdf: robots/piper.urdf
base_frame: base_link
tcp_frame: tcp
flange_frame: link6
arm_joints: [joint1, joint2, joint3, joint4, joint5, joint6]
finger_joints: [joint7, joint8]
driver_joint_names: [joint0, joint1, joint2, joint3, joint4, joint5, joint6]
gripper_range_m: [0.0, 0.08]
home_q_rad: [0.0, 1.2, -1.2, 0.0, 1.1, 0.0]
