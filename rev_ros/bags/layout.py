"""The bag layout shared by `write_episode`, the recorder node and the reader.

One rosbag2 directory per episode, written with rosbags (CDR, rosbag2 format version 9):

| topic | type | content |
|---|---|---|
| /joint_states | sensor_msgs/msg/JointState | joint1..joint6 (rad, rad/s) + `gripper` (opening m) |
| /joint_ctrl_single | sensor_msgs/msg/JointState | 7 positions: joint1..joint6 rad, gripper opening m |
| /camera/color/image_raw | sensor_msgs/msg/Image | rgb8 colour frames |
| /camera/depth/image_raw | sensor_msgs/msg/Image | 32FC1 depth in m (optional) |
| /camera/color/camera_info | sensor_msgs/msg/CameraInfo | intrinsics, one per colour frame |
| /tf_static | tf2_msgs/msg/TFMessage | base_link -> camera optical frame (offline writer only) |
| /rev/target_pose | geometry_msgs/msg/PoseStamped | commanded tcp targets in base_link, control rate (optional) |
| /sim/object_pose | geometry_msgs/msg/PoseStamped | the simulator's object pose in base_link, camera rate (optional) |

/rev/target_pose holds the action labels; /sim/object_pose is written for simulated
demonstrations only, for the state diagnostic.

Header stamps are the recorded times; the bag's log times equal them for offline-written
bags (the recorder logs receive times, as `ros2 bag record` does). Episode facts live in the
rosbag2 metadata `custom_data` (kept by `ros2 bag info`/`reindex`): `rev.episode` (JSON of
EpisodeLog.metadata: task, seed, success, ...), `rev.camera` (JSON: base_T_camera 4x4 and
frame_id) and `rev.format` (layout version).
"""
from rev_ros.arm import robot

JOINT_STATES = '/joint_states'
JOINT_CTRL_SINGLE = '/joint_ctrl_single'
COLOR_IMAGE = '/camera/color/image_raw'
DEPTH_IMAGE = '/camera/depth/image_raw'
COLOR_CAMERA_INFO = '/camera/color/camera_info'
TF_STATIC = '/tf_static'
TARGET_POSE = '/rev/target_pose'
OBJECT_POSE = '/sim/object_pose'

JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
IMAGE_TYPE = 'sensor_msgs/msg/Image'
CAMERA_INFO_TYPE = 'sensor_msgs/msg/CameraInfo'
TF_TYPE = 'tf2_msgs/msg/TFMessage'
POSE_TYPE = 'geometry_msgs/msg/PoseStamped'

# Topic -> message type of every topic the layout knows.
TOPIC_TYPES = {
    JOINT_STATES: JOINT_STATE_TYPE,
    JOINT_CTRL_SINGLE: JOINT_STATE_TYPE,
    COLOR_IMAGE: IMAGE_TYPE,
    DEPTH_IMAGE: IMAGE_TYPE,
    COLOR_CAMERA_INFO: CAMERA_INFO_TYPE,
    TF_STATIC: TF_TYPE,
    TARGET_POSE: POSE_TYPE,
    OBJECT_POSE: POSE_TYPE,
}
REQUIRED_TOPICS = (JOINT_STATES, COLOR_IMAGE)

# custom_data keys (values are strings; JSON where structured).
KEY_EPISODE = 'rev.episode'
KEY_CAMERA = 'rev.camera'
KEY_FORMAT = 'rev.format'
FORMAT_VERSION = '1'

ARM_JOINTS = robot.ARM_JOINTS
GRIPPER_JOINT = robot.GRIPPER_JOINT
FINGER_JOINTS = robot.FINGER_JOINTS
JOINT_STATE_NAMES = tuple(robot.ARM_JOINTS) + (robot.GRIPPER_JOINT,)

STORAGES = ('mcap', 'sqlite3')
STORAGE_SUFFIX = {'mcap': '.mcap', 'sqlite3': '.db3'}
ROSBAG2_VERSION = 9
