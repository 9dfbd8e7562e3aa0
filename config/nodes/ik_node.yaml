# ik_node parameters (mirrors rev_ros.nodes.ik_node.IkNodeConfig field for field).
# Use: ros2 run rev_ros ik_node --ros-args --params-file config/nodes/ik_node.yaml
ik_node:
  ros__parameters:
    target_topic: rev/target_pose        # geometry_msgs/PoseStamped, tcp in base_link
    gripper_topic: rev/gripper_cmd       # std_msgs/Float64, opening m (0 closed .. 0.08 open)
    joint_states_topic: joint_states     # sensor_msgs/JointState (joint1..joint6, gripper)
    command_topic: joint_ctrl_single      # sensor_msgs/JointState, joint1..joint6 rad + gripper m
    status_topic: rev/ik_status          # diagnostic_msgs/DiagnosticStatus
    rate_hz: 200.0                        # command rate, Hz
    status_rate_hz: 10.0                  # status messages per second while unchanged
    base_frame: base_link                 # the only accepted target frame
    target_timeout_s: 0.2                 # stale target -> brake within limits and hold
    limits_file: motion_limits.yaml       # under config/ unless absolute
    workspace_min: [-0.6, -0.7, 0.0]      # m, accepted target box in base_link
    workspace_max: [0.7, 0.7, 0.75]       # m
    reach_radius_m: 0.75                  # m from the shoulder; farther -> 'unreachable'
    resync_threshold_rad: 0.1             # holding and measured this far off (or still this far for 1 s) -> ramp there
    precise_timing: true                  # command cycle on its own deadline-driven thread
    spin_margin_s: 0.0                    # busy-wait before each deadline, s (0: sleep only)
    command_priority: 50                  # SCHED_FIFO priority 1-99 of the command loop thread (refused: a warning); 0 = normal scheduler; start-up only
    tracking_warn_m: 0.05                # status warns while the tcp is farther than this from the target, m
    liveliness_topic: rev/target_stream_alive  # std_msgs/Empty, never published: its publishers' DDS liveliness is watched
    target_liveliness_s: 0.15            # s; every watched target streamer gone this long (kill -9): brake at once; 0 = off
