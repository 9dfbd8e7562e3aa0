# Parameters of recorder_node (mirror RecorderConfig in rev_ros/nodes/recorder_node.py).
recorder_node:
  ros__parameters:
    out_dir: bags
    storage: sqlite3          # sqlite3: readable as is after SIGKILL; mcap: salvage with recover=True
    bag_prefix: episode
    auto_start: false
    task: ''
    seed: -1
    flush_period_s: 0.5
    record_depth: true
    camera_pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # x y z qx qy qz qw in base_link; zeros = unknown
    camera_frame: camera_color_optical_frame
