# sim_bridge_node parameters (mirrors sim_bridge.bridge_config.SimBridgeConfig field for field).
# ros2 run rev_ros sim_bridge_node --ros-args --params-file config/nodes/sim_bridge.yaml
# task / seed changed at run time (ros2 param set) take effect at the next /sim/reset.
sim_bridge_node:
  ros__parameters:
    task: "pick_place"
    seed: 0
    physics_hz: 240.0
    steps_per_tick: 2
    max_catch_up_steps: 24
    joint_state_hz: 200.0
    end_pose_hz: 0.0             # end_pose alone at a lower rate (every n-th joint state); 0 = joint_state_hz
    camera_hz: 30.0
    status_hz: 5.0
    camera_width: 128
    camera_height: 128            # e.g. 640 x 480 as a RealSense (same vertical field of view)
    color_compression: ""         # "" = Image only; "jpeg" | "png": also CompressedImage on <color_topic>/compressed
    depth_encoding: "32FC1"       # 32FC1 m | 16UC1 mm (0 = no reading)
    render_process: false         # true: a child process draws the camera (large images would stall the physics)
    publish_depth: true
    publish_clock: false
    warn_throttle_s: 2.0
    reset_capture_rad: 0.05
    joint_ctrl_topic: "joint_ctrl_single"
    joint_states_topic: "joint_states"
    joint_states_single_topic: "joint_states_single"
    end_pose_topic: "end_pose"
    color_topic: "camera/color/image_raw"
    depth_topic: "camera/depth/image_raw"
    camera_info_topic: "camera/color/camera_info"
    task_status_topic: "sim/task_status"
    clock_topic: "/clock"
    reset_service: "sim/reset"
    base_frame: "base_link"
    camera_frame: "camera_color_optical_frame"
