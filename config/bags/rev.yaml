# The project's own layout: `rev record-demos`, the recorder node, and `ros2 bag record` of a
# running stack (no custom_data, no tcp targets needed).
name: rev
description: ReV-ROS topics (sim_bridge / recorder), joint1..joint6 + gripper
joint_names: rev
base_frame: base_link
calibration: null
streams:
  joint_states:
    - {topic: /joint_states, type: sensor_msgs/msg/JointState}
  joint_commands:
    - {topic: /joint_ctrl_single, type: sensor_msgs/msg/JointState}
  color:
    - {topic: /camera/color/image_raw, type: sensor_msgs/msg/Image}
    - {topic: /camera/color/image_raw/compressed, type: sensor_msgs/msg/CompressedImage}
  depth:
    - {topic: /camera/depth/image_raw, type: sensor_msgs/msg/Image}
  camera_info:
    - {topic: /camera/color/camera_info, type: sensor_msgs/msg/CameraInfo}
  tf_static:
    - {topic: /tf_static, type: tf2_msgs/msg/TFMessage}
  targets:
    - {topic: /rev/target_pose, type: geometry_msgs/msg/PoseStamped}
  object_pose:
    - {topic: /sim/object_pose, type: geometry_msgs/msg/PoseStamped}
  marker:
    - {topic: /rev/episode_marker, type: std_msgs/msg/Bool}
    - {topic: /rev/episode_marker, type: std_msgs/msg/Empty}
