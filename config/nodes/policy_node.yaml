# ROS parameters of policy_node (mirrors rev_ros/nodes/policy_node.py PolicyNodeConfig).
policy_node:
  ros__parameters:
    checkpoint: ''            # '' = the bundled share/rev_ros/checkpoints/pick_place
    device: cpu
    ddim_steps: 0             # 0 = the checkpoint's default
    tpp_every: 0              # 0 = predict the temporal slot once per referring point
    interpolator: ldh         # ldh | linear | cubic | min_snap
    control_rate_hz: 30.0
    lookahead: 3
    camera_timeout_s: 0.5
    step_budget_ms: 100.0
    auto_start: true
    base_frame: base_link
    extra_frames: [world]
    extra_frame_poses: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    workspace_min: [-0.1, -0.45, 0.02]
    workspace_max: [0.6, 0.45, 0.6]
    max_reach_m: 0.62
    image_topic: camera/color/image_raw
    joint_states_topic: joint_states
    referring_point_topic: referring_point
    target_pose_topic: rev/target_pose
    gripper_topic: rev/gripper_cmd
    anchors_topic: rev/anchors
    markers_topic: rev/markers
    status_topic: rev/policy_status
