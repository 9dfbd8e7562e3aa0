# AgileX piper_ros (piper_single_ctrl) with realsense2_camera, recorded with `ros2 bag record`.
# joint_states_single names joint0..joint5 plus joint6 = gripper opening; joint_ctrl_single is
# the leader arm in leader-follower teleoperation (or whatever drove the follower).
name: piper_ros_realsense
description: piper_ros joint0..joint6 + realsense2_camera (raw or compressed colour, 16UC1 depth)
joint_names: vendor
base_frame: base_link
calibration: null
streams:
  joint_states:
    - {topic: /joint_states_single, type: sensor_msgs/msg/JointState}
  joint_commands:
    - {topic: /joint_ctrl_single, type: sensor_msgs/msg/JointState}
  color:
    - {topic: /camera/camera/color/image_raw, type: sensor_msgs/msg/Image}
    - {topic: /camera/camera/color/image_raw/compressed, type: sensor_msgs/msg/CompressedImage}
    - {topic: /camera/color/image_raw, type: sensor_msgs/msg/Image}
    - {topic: /camera/color/image_raw/compressed, type: sensor_msgs/msg/CompressedImage}
  depth:
    - {topic: /camera/camera/aligned_depth_to_color/image_raw, type: sensor_msgs/msg/Image}
    - {topic: /camera/aligned_depth_to_color/image_raw, type: sensor_msgs/msg/Image}
  camera_info:
    - {topic: /camera/camera/color/camera_info, type: sensor_msgs/msg/CameraInfo}
    - {topic: /camera/color/camera_info, type: sensor_msgs/msg/CameraInfo}
  tf_static:
    - {topic: /tf_static, type: tf2_msgs/msg/TFMessage}
  marker:
    - {topic: /episode_marker, type: std_msgs/msg/Bool}
    - {topic: /episode_marker, type: std_msgs/msg/Empty}
