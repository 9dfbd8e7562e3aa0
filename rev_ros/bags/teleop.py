"""Write a simulated episode the way `ros2 bag record` records a teleoperated PiPER.

The bag holds what a leader-follower set-up with piper_ros and realsense2_camera gives:

| topic | type | content |
|---|---|---|
| /joint_states_single | sensor_msgs/JointState | follower joints joint0..joint5 rad, joint6 = gripper opening m |
| /joint_ctrl_single | sensor_msgs/JointState | the leader's joints (7 positions, joint1..6 rad + opening m) |
| /camera/camera/color/image_raw[/compressed] | Image rgb8 or CompressedImage png / jpeg | colour |
| /camera/camera/aligned_depth_to_color/image_raw | sensor_msgs/Image 16UC1 | depth in mm |
| /camera/camera/color/camera_info | sensor_msgs/CameraInfo | intrinsics |
| /tf_static | tf2_msgs/TFMessage | base_link -> camera_link (a static publisher), camera_link -> optical |

No custom_data, no tcp targets, no simulator state. The leader arm is where the operator puts
it: the inverse kinematics of the expert's tcp target, solved without the follower's motion
limits. Log times are the header stamps.
"""
import numpy as np

from rev_ros.arm import robot
from rev_ros.bags import layout, messages
from rev_ros.bags.writer import BagWriter
from rev_ros.rollout.episode_log import EpisodeLog

JOINT_STATES = '/joint_states_single'
JOINT_CTRL = '/joint_ctrl_single'
COLOR = '/camera/camera/color/image_raw'
DEPTH = '/camera/camera/aligned_depth_to_color/image_raw'
CAMERA_INFO = '/camera/camera/color/camera_info'
CAMERA_LINK = 'camera_link'
VENDOR_NAMES = tuple(f'joint{i}' for i in range(7))
COLOR_FORMATS = ('raw', 'png', 'jpeg')
# camera_link (x forward, z up) -> optical frame (z forward, x right, y down), as realsense2_camera.
LINK_T_OPTICAL = np.array([[0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, 1]], np.float64)


def leader_joints(log: EpisodeLog, ik) -> np.ndarray:
    """(S, 7) leader arm commands at the target stamps: IK of each target (warm-started from the
    previous solution, the first from the measured start) and the commanded opening held then.

    Args:
        log: an episode recorded with its tcp targets.
        ik: an `IkSolver`.
    """
    if log.targets is None or not len(log.targets):
        raise ValueError('a teleoperation bag is made from an episode with its tcp targets')
    q = np.asarray(log.q[0], np.float64)
    out = np.zeros((len(log.targets), 7))
    opening = _held(log.target_times, log.cmd_times, log.cmd[:, 6]) if len(log.cmd_times) else \
        _held(log.target_times, log.joint_times, log.gripper)
    for i, pose in enumerate(np.asarray(log.targets, np.float64)):
        q = np.asarray(ik.solve(pose[:3], pose[3:], q).q, np.float64)
        out[i, :6], out[i, 6] = q, opening[i]
    return out


def _held(at, times, values):
    idx = np.clip(np.searchsorted(times, at, side='right') - 1, 0, len(values) - 1)
    return np.asarray(values)[idx]


def compressed_image(t: float, rgb: np.ndarray, frame_id: str, fmt: str):
    """sensor_msgs/CompressedImage of an RGB frame, with the format string image_transport writes."""
    import cv2
    ok, data = cv2.imencode('.png' if fmt == 'png' else '.jpg', np.ascontiguousarray(rgb[..., ::-1]))
    if not ok:
        raise ValueError(f'cannot encode a {rgb.shape} frame as {fmt}')
    cls = messages.typestore().types['sensor_msgs/msg/CompressedImage']
    return cls(header=messages.header(t, frame_id), format=f'bgr8; {fmt} compressed bgr8',
               data=np.frombuffer(data.tobytes(), np.uint8))


def depth_mm_image(t: float, depth_m: np.ndarray, frame_id: str):
    """sensor_msgs/Image 16UC1 (mm, 0 = no reading) from depth in m."""
    mm = np.where(np.isfinite(depth_m), np.round(np.asarray(depth_m, np.float64) * 1000.0), 0.0)
    raw = np.ascontiguousarray(np.clip(mm, 0, 65535).astype('<u2')).view(np.uint8).reshape(-1)
    h, w = depth_m.shape
    return messages.typestore().types[layout.IMAGE_TYPE](
        header=messages.header(t, frame_id), height=h, width=w, encoding='16UC1', is_bigendian=0,
        step=w * 2, data=raw)


def _tf_chain(t: float, base_T_optical: np.ndarray, optical_frame: str):
    """/tf_static messages: base_link -> camera_link, camera_link -> optical (two publishers)."""
    base_T_link = base_T_optical @ np.linalg.inv(LINK_T_OPTICAL)
    return [messages.tf_static(t, robot.BASE_FRAME, CAMERA_LINK, base_T_link),
            messages.tf_static(t, CAMERA_LINK, optical_frame, LINK_T_OPTICAL)]


def write_teleop_episode(bag_dir, log: EpisodeLog, ik, color_format: str = 'png', storage: str = 'mcap',
                         compress: bool = True):
    """Write one episode as a teleoperation recording (module docstring); returns the bag path."""
    if color_format not in COLOR_FORMATS:
        raise ValueError(f'color_format must be one of {COLOR_FORMATS}, got {color_format!r}')
    leader = leader_joints(log, ik)
    color_topic = COLOR if color_format == 'raw' else COLOR + '/compressed'
    topics = {JOINT_STATES: layout.JOINT_STATE_TYPE, JOINT_CTRL: layout.JOINT_STATE_TYPE,
              color_topic: layout.IMAGE_TYPE if color_format == 'raw' else 'sensor_msgs/msg/CompressedImage'}
    if log.depth is not None:
        topics[DEPTH] = layout.IMAGE_TYPE
    if log.camera is not None:
        topics[CAMERA_INFO] = layout.CAMERA_INFO_TYPE
        topics[layout.TF_STATIC] = layout.TF_TYPE
    items = []
    for t, q, g in zip(log.joint_times, log.q, log.gripper):
        items.append((t, JOINT_STATES, messages.joint_state(t, VENDOR_NAMES, np.append(q, g))))
    for t, cmd in zip(log.target_times, leader):
        items.append((t, JOINT_CTRL, messages.joint_state(t, (), cmd)))
    frame = log.camera.frame_id if log.camera is not None else layout.robot.BASE_FRAME
    for i, t in enumerate(log.image_times):
        rgb = log.rgb[i]
        msg = messages.rgb_image(t, rgb, frame) if color_format == 'raw' else \
            compressed_image(t, rgb, frame, color_format)
        items.append((t, color_topic, msg))
        if log.depth is not None:
            items.append((t, DEPTH, depth_mm_image(t, log.depth[i], frame)))
        if log.camera is not None:
            items.append((t, CAMERA_INFO, messages.camera_info(t, log.camera)))
    if log.camera is not None:
        t0 = float(min(log.joint_times[0], log.image_times[0]))
        items += [(t0, layout.TF_STATIC, m) for m in _tf_chain(t0, np.asarray(log.camera.base_T_camera), frame)]
    items.sort(key=lambda it: it[0])
    with BagWriter(bag_dir, storage, topics, None, compress and storage == 'mcap') as writer:
        for t, topic, msg in items:
            writer.write(topic, messages.seconds_to_ns(t), messages.serialize(msg))
    return writer.path
