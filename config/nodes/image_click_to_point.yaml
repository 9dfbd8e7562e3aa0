# ROS parameters of image_click_to_point (mirrors rev_ros/nodes/image_click_to_point.py ImageClickConfig).
image_click_to_point:
  ros__parameters:
    image_topic: camera/color/image_raw     # rqt_image_view publishes clicks on <image_topic>_mouse_left
    click_topic: ''                         # '' = image_topic + '_mouse_left'
    depth_topic: camera/depth/image_raw
    camera_info_topic: camera/color/camera_info
    output_topic: referring_point
    base_frame: base_link
    camera_pose: []                         # x y z qx qy qz qw of the optical frame; [] = config/sim.yaml's camera
    window_px: 1                            # 3x3 px depth window (median of the valid depths)
    max_depth_m: 5.0
