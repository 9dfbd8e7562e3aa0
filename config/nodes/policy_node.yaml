# ROS parameters of policy_node (mirrors rev_ros/nodes/policy_node.py PolicyNodeConfig).
policy_node:
  ros__parameters:
    checkpoint: ''            # '' = the bundled share/rev_ros/checkpoints/pick_place
    device: cpu
    ddim_steps: 0             # 0 = the checkpoint's default
    tpp_every: 0              # 0 = predict the temporal slot once per referring point
    gripper_guard: []         # [] = the checkpoint's (slots kept free before / from a planned gripper change); [0, 0] = the paper's TPP
    interpolator: ldh         # ldh | linear | cubic | min_snap
    method: rev               # rev | none | guided | dp_concat (rev_core.methods.load_method; start-up only)
    planner: process          # process: the policy plans in a child process (no shared interpreter lock with the 30 Hz stream) | thread
    stream: process           # process: a child process (node policy_node_stream) publishes the targets, sharing no interpreter lock with this node | thread
    control_rate_hz: 30.0
    stream_priority: 50        # SCHED_FIFO priority (1-99) of the thread that publishes the targets (refused: a warning); 0 = normal scheduling (start-up only)
    planner_priority: 0        # SCHED_FIFO priority (1-99) of the planner process's planning thread, below stream_priority (refused: a warning); 0 = normal scheduling (start-up only)
    planner_priority_scope: reaction  # reaction: planner_priority only for a plan with new points until its anchors are out; all: for every plan (start-up only)
    planner_nice: 0            # CFS nice (-20..0) of the planning thread and its task group, same scope (refused: a warning); 0 = left alone (start-up only)
    lookahead: 3               # targets left (100 ms) when the next segment is planned
    adaptive_lookahead: true   # plan earlier when recent planning steps were slower than that
    camera_timeout_s: 0.5
    step_budget_ms: 100.0
    auto_start: false         # wait in 'ready' for rev/reset or a referring point
    joint_state_timeout_s: 0.5
    arm_jump_m: 0.05
    camera_width: 0           # 0 = any size (centre-cropped and resized to the model input); else only this width
    camera_height: 0          # 0 = any size; else only this height
    image_transport: raw      # raw: Image on image_topic | compressed: CompressedImage on <image_topic>/compressed
    retarget_m: 0.05          # a point moved by at most this keeps its slot k (moving point)
    max_path_points: 16       # a referring_path with more poses is rejected (unread when its size tells)
    min_replan_interval_s: 0.25
    time_scale_referring: true
    referring_max_speed_mps: 0.15
    referring_dwell: 4
    referring_max_stretch: 16.0  # a time-scaled segment lasts at most 16x its plan (unreachable points)
    reach_tolerance_m: 0.005  # a referring anchor's last target is streamed again until the tcp is this close, m
    reach_max_hold_s: 0.6     # for at most this long (0: never wait), s
    lead_moving_points: true  # aim a moving point where it will be when the arm gets there
    point_lead_s: 0.1         # lead beyond the planned time to the anchor (servo lag), s
    follow_moving_points: true  # targets near a moving point's anchor follow the point as they are streamed
    follow_max_offset_m: 0.08   # cap of that shift, m
    target_liveliness_s: 0.1  # DDS liveliness lease offered on liveliness_topic, s (ik_node brakes within 0.15 s of this node's death); 0 = none
    liveliness_topic: rev/target_stream_alive  # std_msgs/Empty, never published
    base_frame: base_link
    frame_aliases: []         # e.g. [map, world]: frames equal to base_link (RViz's fixed frame)
    extra_frames: [world]
    extra_frame_poses: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    workspace_min: [-0.1, -0.45, 0.02]
    workspace_max: [0.6, 0.45, 0.6]
    max_reach_m: 0.62
    image_topic: camera/color/image_raw
    joint_states_topic: joint_states
    referring_point_topic: referring_point
    referring_path_topic: referring_path
    ik_status_topic: rev/ik_status
    target_pose_topic: rev/target_pose
    gripper_topic: rev/gripper_cmd
    anchors_topic: rev/anchors
    markers_topic: rev/markers
    status_topic: rev/policy_status
