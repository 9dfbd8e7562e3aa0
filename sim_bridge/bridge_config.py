"""Parameters of sim_bridge_node (mirrored 1:1 by config/nodes/sim_bridge.yaml; no rclpy here)."""
from dataclasses import dataclass

COLOR_COMPRESSIONS = ('', 'jpeg', 'png')
DEPTH_ENCODINGS = ('32FC1', '16UC1')


@dataclass
class SimBridgeConfig:
    """ROS-facing settings of the simulation bridge.

    Args:
        task: task loaded at the next reset (config/tasks/<task>.yaml, '-via' allowed).
        seed: layout seed used at the next reset.
        physics_hz: physics rate, Hz (simulated time advances in real time).
        steps_per_tick: physics steps per timer tick (timer at physics_hz / steps_per_tick).
        max_catch_up_steps: most physics steps one tick may run to catch up with wall time.
        joint_state_hz: rate of /joint_states, joint_states_single and end_pose, Hz.
        end_pose_hz: a lower rate of end_pose alone, Hz (every n-th joint state, n =
            round(joint_state_hz / end_pose_hz)); 0 = joint_state_hz. No node of the stack reads
            end_pose, only observers do (`rev demo`'s recorder; `rev bench referring` samples the
            tcp at 50 Hz).
        camera_hz: rate of the colour / depth images and camera_info, Hz.
        status_hz: rate of /sim/task_status, Hz.
        camera_width: image width, px (rendered with the vertical field of view of config/sim.yaml,
            so a 640 x 480 image holds the square view in its centre 480 x 480; from about that
            size on, set render_process).
        camera_height: image height, px.
        color_compression: '' (colour as sensor_msgs/Image only), 'jpeg' or 'png': also as
            sensor_msgs/CompressedImage on `<color_topic>/compressed`, as image_transport does.
        depth_encoding: '32FC1' (m) or '16UC1' (mm, 0 = no reading, as a RealSense's aligned depth).
        render_process: render the camera in a child process with a mirror of the world, so that
            drawing a large image does not hold up the physics and the joint states.
        publish_depth: publish the depth image.
        publish_clock: publish simulated time on /clock and stamp messages with it.
        warn_throttle_s: minimum seconds between repeated warnings.
        reset_capture_rad: after a start or a /sim/reset (the arm teleported to its start pose)
            the arm holds that pose until a joint command comes within this of it on every
            joint, rad: a command source still holding the old pose must ramp to the new one
            (ik_node resyncs) instead of swinging the arm back through the scene.
        joint_ctrl_topic: command input (vendor joint_ctrl_single).
        joint_states_topic: arm + gripper state output.
        joint_states_single_topic: vendor-style state output (joint0..joint6).
        end_pose_topic: tcp pose output (geometry_msgs/Pose).
        color_topic: colour image output (rgb8).
        depth_topic: depth image output (depth_encoding).
        camera_info_topic: intrinsics output.
        task_status_topic: diagnostic status output.
        clock_topic: simulated clock output.
        reset_service: std_srvs/Trigger reset service.
        base_frame: frame of joint states and poses.
        camera_frame: optical frame of the images.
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
    camera_width: int = 128
    camera_height: int = 128
    color_compression: str = ''
    depth_encoding: str = '32FC1'
    render_process: bool = False
    publish_depth: bool = True
    publish_clock: bool = False
    warn_throttle_s: float = 2.0
    reset_capture_rad: float = 0.05
    joint_ctrl_topic: str = 'joint_ctrl_single'
    joint_states_topic: str = 'joint_states'
    joint_states_single_topic: str = 'joint_states_single'
    end_pose_topic: str = 'end_pose'
    color_topic: str = 'camera/color/image_raw'
    depth_topic: str = 'camera/depth/image_raw'
    camera_info_topic: str = 'camera/color/camera_info'
    task_status_topic: str = 'sim/task_status'
    clock_topic: str = '/clock'
    reset_service: str = 'sim/reset'
    base_frame: str = 'base_link'
    camera_frame: str = 'camera_color_optical_frame'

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
