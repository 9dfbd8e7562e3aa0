# AgileX's newer agx_arm_ros driver: measured joints on /feedback/joint_states, commands on
# /control/joint_states; camera as realsense2_camera publishes it.
name: agx_arm_ros
description: agx_arm_ros /feedback + /control joint states + realsense2_camera
joint_names: auto
base_frame: base_link
calibration: null
streams:
  joint_states:
    - {topic: /feedback/joint_states, type: sensor_msgs/msg/JointState}
  joint_commands:
    - {topic: /control/joint_states, type: sensor_msgs/msg/JointState}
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
