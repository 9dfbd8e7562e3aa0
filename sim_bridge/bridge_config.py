"""Parameters of sim_bridge_node (config/nodes/sim_bridge.yaml is generated from them by
`rev config dump`; no rclpy here)."""
from dataclasses import dataclass, fields

from rev_msgs_py import topics

COLOR_COMPRESSIONS = ('', 'jpeg', 'png')
DEPTH_ENCODINGS = ('32FC1', '16UC1')


@dataclass
class SimBridgeConfig:
    """ROS-facing settings of the simulation bridge.

    Args:
        task: task built at the next /sim/reset, a name of config/tasks/ with an optional '-via' suffix;
            a change at run time waits for that reset.
        seed: layout seed of the next /sim/reset, any integer; a change at run time waits for that reset.
        physics_hz: physics steps per simulated second, Hz (> 0); simulated time follows wall time.
        steps_per_tick: physics steps per tick of the physics loop, 1 to max_catch_up_steps.
        max_catch_up_steps: most physics steps one tick may run to catch up with wall time, 1 to 10000 and
            >= steps_per_tick.
        joint_state_hz: rate of joint_states, joint_states_single and end_pose, Hz (1 to 1000).
        end_pose_hz: rate of end_pose alone, Hz (0 to 1000), taken as every n-th joint state
            (n = round(joint_state_hz / end_pose_hz)); 0 = joint_state_hz. Only observers read end_pose.
        camera_hz: rate of the colour and depth images and camera_info, Hz (0.5 to 120).
        status_hz: rate of sim/task_status, Hz (0.1 to 100).
        camera_width: rendered image width, px (>= 8), with config/sim.yaml's vertical field of view, so
            a 640 x 480 image holds the square view in its centre 480 x 480.
        camera_height: rendered image height, px (>= 8).
        color_compression: '' (colour as sensor_msgs/Image only), 'jpeg' or 'png' (also as
            sensor_msgs/CompressedImage on `<color_topic>/compressed`, as image_transport does).
        depth_encoding: '32FC1' (m) or '16UC1' (mm, 0 = no reading, as a RealSense's aligned depth).
        render_process: draw the camera in a child process holding a mirror of the world, so that a large
            image does not hold up the physics and the joint states.
        publish_depth: publish the depth image.
        publish_clock: publish simulated time on clock_topic and stamp every message with it.
        warn_throttle_s: shortest interval between two repeats of one warning, s (0 to 60).
        reset_capture_rad: after a start or a /sim/reset the arm holds its start pose until a joint command
            comes this close to it on every joint, rad (0.0001 to 3.2), so a stale command cannot swing
            it back.
        joint_ctrl_topic: joint command input (sensor_msgs/JointState, joint1..joint6 rad + gripper m).
        joint_states_topic: arm and gripper state output (sensor_msgs/JointState, joint1..joint6 + gripper).
        joint_states_single_topic: the vendor driver's state output (sensor_msgs/JointState, joint0..joint6).
        end_pose_topic: tcp pose output (geometry_msgs/Pose in base_frame, no header).
        color_topic: colour image output (sensor_msgs/Image rgb8).
        depth_topic: depth image output (sensor_msgs/Image in depth_encoding).
        camera_info_topic: camera intrinsics output (sensor_msgs/CameraInfo).
        task_status_topic: task progress output (diagnostic_msgs/DiagnosticStatus).
        clock_topic: simulated clock output (rosgraph_msgs/Clock), with publish_clock.
        reset_service: the reset service (std_srvs/Trigger).
        base_frame: frame of the joint states, the tcp pose and the transforms.
        camera_frame: optical frame of the images and camera_info.
    """

    task: str = 'pick_place'
    seed: int = 0
    physics_hz: float = 240.0
    steps_per_tick: int = 2
    max_catch_up_steps: int = 24
    joint_state_hz: float = 200.0
    end_pose_hz: float = 0.0
    camera_hz: float = 30.0
    status_hz: float = 5.0
    camera_width: int = topics.SIM_IMAGE_SIZE_PX
    camera_height: int = topics.SIM_IMAGE_SIZE_PX
    color_compression: str = ''
    depth_encoding: str = '32FC1'
    render_process: bool = False
    publish_depth: bool = True
    publish_clock: bool = False
    warn_throttle_s: float = 2.0
    reset_capture_rad: float = 0.05
    joint_ctrl_topic: str = topics.JOINT_CTRL_SINGLE
    joint_states_topic: str = topics.JOINT_STATES
    joint_states_single_topic: str = topics.JOINT_STATES_SINGLE
    end_pose_topic: str = topics.END_POSE
    color_topic: str = topics.COLOR_IMAGE
    depth_topic: str = topics.DEPTH_IMAGE
    camera_info_topic: str = topics.COLOR_CAMERA_INFO
    task_status_topic: str = topics.TASK_STATUS
    clock_topic: str = topics.CLOCK
    reset_service: str = topics.SIM_RESET
    base_frame: str = topics.BASE_FRAME
    camera_frame: str = topics.CAMERA_OPTICAL_FRAME

    def __post_init__(self):
        for name in ('physics_hz', 'joint_state_hz', 'camera_hz', 'status_hz'):
            if getattr(self, name) <= 0:
                raise ValueError(f'{name} must be positive')
        if self.camera_width < 1 or self.camera_height < 1:
            raise ValueError('camera_width and camera_height must be >= 1 px')
        if self.color_compression not in COLOR_COMPRESSIONS:
            raise ValueError(f'color_compression must be one of {COLOR_COMPRESSIONS}, got {self.color_compression!r}')
        if self.depth_encoding not in DEPTH_ENCODINGS:
            raise ValueError(f'depth_encoding must be one of {DEPTH_ENCODINGS}, got {self.depth_encoding!r}')
        if self.end_pose_hz < 0:
            raise ValueError('end_pose_hz must be >= 0 (0 = joint_state_hz)')
        if self.reset_capture_rad <= 0:
            raise ValueError('reset_capture_rad must be positive')
        if self.steps_per_tick < 1 or self.max_catch_up_steps < self.steps_per_tick:
            raise ValueError('need 1 <= steps_per_tick <= max_catch_up_steps')


# A change of these needs a restart (`ros2 param set` refuses it); the others take effect live:
# task and seed at the next /sim/reset, rates at once.
READ_ONLY = ('physics_hz', 'steps_per_tick', 'camera_width', 'camera_height', 'color_compression', 'depth_encoding',
             'render_process', 'publish_clock', 'base_frame', 'camera_frame') + tuple(
                 f.name for f in fields(SimBridgeConfig) if f.name.endswith(('_topic', '_service')))
RANGES = {'joint_state_hz': (1.0, 1000.0), 'end_pose_hz': (0.0, 1000.0), 'camera_hz': (0.5, 120.0),
          'status_hz': (0.1, 100.0), 'warn_throttle_s': (0.0, 60.0), 'max_catch_up_steps': (1, 10000),
          'reset_capture_rad': (1e-4, 3.2)}
