"""Every topic, service and frame name used system-wide (all remappable at run time), and the
simulated camera's image size, so that each is written once.

Every name is relative (no leading slash), as the vendor's piper_ctrl_single_node uses them, so
it follows the node's namespace: at the root namespace `rev/target_pose` is `/rev/target_pose`,
under `-r __ns:=/left` it is `/left/rev/target_pose`. Only `/clock` is global.
"""

# Referring points (geometry_msgs/PointStamped).
REFERRING_POINT = 'referring_point'
REFERRING_PATH = 'referring_path'  # nav_msgs/Path, several points in order
CLICKED_POINT = 'clicked_point'  # RViz "Publish Point" tool

# Policy outputs.
TARGET_POSE = 'rev/target_pose'  # geometry_msgs/PoseStamped, tcp in base_link, control rate
GRIPPER_CMD = 'rev/gripper_cmd'  # std_msgs/Float64, total gripper opening in m (0 .. 0.08)
# std_msgs/Empty, never published: its publisher's DDS liveliness lease says the target streamer lives
TARGET_STREAM_ALIVE = 'rev/target_stream_alive'
ANCHORS = 'rev/anchors'  # nav_msgs/Path, the predicted anchor poses
MARKERS = 'rev/markers'  # visualization_msgs/MarkerArray for RViz
POLICY_STATUS = 'rev/policy_status'  # diagnostic_msgs/DiagnosticStatus
IK_STATUS = 'rev/ik_status'  # diagnostic_msgs/DiagnosticStatus

# Robot (vendor driver interface, stood in for by sim_bridge_node).
JOINT_STATES = 'joint_states'  # sensor_msgs/JointState, arm + finger joints
JOINT_CTRL_SINGLE = 'joint_ctrl_single'  # sensor_msgs/JointState, 6 joints rad + opening m
JOINT_STATES_SINGLE = 'joint_states_single'  # sensor_msgs/JointState, joint0..joint6
END_POSE = 'end_pose'  # geometry_msgs/Pose, no header

# Camera.
COLOR_IMAGE = 'camera/color/image_raw'  # sensor_msgs/Image rgb8
DEPTH_IMAGE = 'camera/depth/image_raw'  # sensor_msgs/Image 32FC1 (m)
COLOR_CAMERA_INFO = 'camera/color/camera_info'  # sensor_msgs/CameraInfo
SIM_IMAGE_SIZE_PX = 128  # side of the simulated camera's square image (config/sim.yaml, sim_bridge_node)

# Simulation.
TASK_STATUS = 'sim/task_status'  # diagnostic_msgs/DiagnosticStatus
CLOCK = '/clock'  # rosgraph_msgs/Clock

# Services (std_srvs/Trigger unless a node documents otherwise).
SIM_RESET = 'sim/reset'
POLICY_RESET = 'rev/reset'
POLICY_CLEAR_POINT = 'rev/clear_referring_point'

# Frames.
BASE_FRAME = 'base_link'
TCP_FRAME = 'tcp'
CAMERA_OPTICAL_FRAME = 'camera_color_optical_frame'
