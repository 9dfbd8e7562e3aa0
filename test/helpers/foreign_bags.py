"""Bags written the way other tools write them: rosbags' own Writer and typestore, no project code.

Layouts:
- 'vendor': piper_ros + realsense2_camera as `ros2 bag record` keeps them: /joint_states_single
  (joint0..joint6, joint6 = gripper), /joint_ctrl_single (leader arm), colour as CompressedImage
  on /camera/camera/color/image_raw/compressed (or raw Image), 16UC1 depth in mm on
  /camera/camera/aligned_depth_to_color/image_raw, camera_info, a /tf_static chain
  base_link -> camera_link -> camera_color_optical_frame; no custom_data.
- 'live': the project's own live names as `ros2 bag record` of a running stack gives them:
  /joint_states with joint1..joint8 (fingers, no `gripper` entry), /joint_ctrl_single,
  /camera/color/image_raw rgb8, 32FC1 depth, camera_info; no custom_data, no targets, no TF.
- 'agx': agx_arm_ros /feedback/joint_states + /control/joint_states, realsense colour raw.
"""
import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
LINK_T_OPTICAL = np.array([[0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, 1]], float)


def _header(t, frame=''):
    ns = int(round(t * 1e9))
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9),
                                    frame_id=frame)


def _joints(t, names, pos):
    return T['sensor_msgs/msg/JointState'](header=_header(t), name=list(names), position=np.asarray(pos, float),
                                           velocity=np.zeros(0), effort=np.zeros(0))


def _image(t, arr, encoding, frame):
    arr = np.ascontiguousarray(arr)
    h, w = arr.shape[:2]
    return T['sensor_msgs/msg/Image'](header=_header(t, frame), height=h, width=w, encoding=encoding, is_bigendian=0,
                                      step=arr.strides[0], data=arr.view(np.uint8).reshape(-1))


def _compressed(t, rgb, frame, fmt):
    import cv2
    ok, data = cv2.imencode('.png' if fmt == 'png' else '.jpg', rgb[..., ::-1].copy())
    assert ok
    return T['sensor_msgs/msg/CompressedImage'](header=_header(t, frame), format=f'bgr8; {fmt} compressed bgr8',
                                                data=np.frombuffer(data.tobytes(), np.uint8))


def _info(t, k, w, h, frame):
    p = np.zeros((3, 4))
    p[:, :3] = k
    roi = T['sensor_msgs/msg/RegionOfInterest'](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return T['sensor_msgs/msg/CameraInfo'](header=_header(t, frame), height=h, width=w, distortion_model='plumb_bob',
                                           d=np.zeros(5), k=np.asarray(k, float).reshape(-1), r=np.eye(3).reshape(-1),
                                           p=p.reshape(-1), binning_x=0, binning_y=0, roi=roi)


def _tf(t, parent, child, m):
    qx, qy, qz, qw = Rotation.from_matrix(m[:3, :3]).as_quat()
    tr = T['geometry_msgs/msg/Transform'](translation=T['geometry_msgs/msg/Vector3'](*map(float, m[:3, 3])),
                                          rotation=T['geometry_msgs/msg/Quaternion'](x=qx, y=qy, z=qz, w=qw))
    st = T['geometry_msgs/msg/TransformStamped'](header=_header(t, parent), child_frame_id=child, transform=tr)
    return T['tf2_msgs/msg/TFMessage'](transforms=[st])


def to_realsense(rgb, k, depth=None, size=(640, 480)):
    """Frames and K of a square sim camera as a wider RealSense-like image: scaled so the height
    matches, the sides padded grey, so the centre crop holds the original view."""
    import cv2
    w, h = size
    side = rgb.shape[1]
    s = h / side
    pad = (w - h) // 2
    big = np.full((h, w, 3), 127, np.uint8)
    big[:, pad:pad + h] = cv2.resize(rgb, (h, h), interpolation=cv2.INTER_LINEAR)
    k2 = np.array(k, float)
    k2[:2] *= s
    k2[0, 2] += pad
    d2 = None
    if depth is not None:
        d2 = np.zeros((h, w), np.float32)
        d2[:, pad:pad + h] = cv2.resize(depth, (h, h), interpolation=cv2.INTER_NEAREST)
    return big, k2, d2


def write_bag(path, logs, layout='vendor', color='jpeg', size=None, marker=None, gap_s=3.0, storage='mcap'):
    """Write EpisodeLogs (one, or several one after another: a session) as one bag.

    Args:
        path: bag directory to create.
        logs: EpisodeLogs; each later one is shifted to start `gap_s` after the previous ends.
        layout: 'vendor', 'live' or 'agx' (module docstring).
        color: 'raw', 'jpeg' or 'png' (vendor / agx colour transport).
        size: (W, H) to re-frame square frames as (to_realsense), or None to keep them.
        marker: None, 'empty' or 'bool': an /episode_marker at each episode start (bool: and
            False at each end).
    Returns:
        list of (start, end) s of the episodes as written.
    """
    items, spans, offset = [], [], 1.0
    arm_names = [f'joint{i}' for i in range(6)] + ['joint6'] if layout == 'vendor' else \
        [f'joint{i}' for i in range(1, 9)] if layout == 'live' else [f'joint{i}' for i in range(1, 7)] + ['gripper']
    js_topic = {'vendor': '/joint_states_single', 'live': '/joint_states', 'agx': '/feedback/joint_states'}[layout]
    cmd_topic = {'vendor': '/joint_ctrl_single', 'live': '/joint_ctrl_single', 'agx': '/control/joint_states'}[layout]
    cam = '/camera/color' if layout == 'live' else '/camera/camera/color'
    color_topic = f'{cam}/image_raw' if color == 'raw' or layout == 'live' else f'{cam}/image_raw/compressed'
    depth_topic = '/camera/depth/image_raw' if layout == 'live' else '/camera/camera/aligned_depth_to_color/image_raw'
    frame = 'camera_color_optical_frame'
    for n, log in enumerate(logs):
        shift = offset - float(log.joint_times[0]) + (0.0 if n == 0 else gap_s)
        start = float(log.joint_times[0]) + shift
        for t, q, g in zip(log.joint_times + shift, log.q, log.gripper):
            pos = np.append(q, g) if layout != 'live' else np.concatenate([q, [g / 2, g / 2]])
            items.append((t, js_topic, _joints(t, arm_names, pos)))
        for t, c in zip(log.cmd_times + shift, log.cmd):
            items.append((t, cmd_topic, _joints(t, (), c)))
        for i, t in enumerate(log.image_times + shift):
            rgb, k = log.rgb[i], log.camera.k
            d = None if log.depth is None else log.depth[i]
            if size is not None:
                rgb, k, d = to_realsense(rgb, k, d, size)
            h, w = rgb.shape[:2]
            msg = _image(t, rgb, 'rgb8', frame) if color_topic.endswith('image_raw') else \
                _compressed(t, rgb, frame, color)
            items.append((t, color_topic, msg))
            items.append((t, f'{cam}/camera_info', _info(t, k, w, h, frame)))
            if d is not None:
                if layout == 'live':
                    items.append((t, depth_topic, _image(t, d.astype('<f4'), '32FC1', frame)))
                else:
                    mm = np.where(np.isfinite(d), np.round(d * 1000), 0).astype('<u2')
                    items.append((t, depth_topic, _image(t, mm, '16UC1', frame)))
        end = float(log.joint_times[-1]) + shift
        if marker:
            kind = 'std_msgs/msg/Empty' if marker == 'empty' else 'std_msgs/msg/Bool'
            items.append((start - 0.05, '/episode_marker', T[kind]() if marker == 'empty' else T[kind](data=True)))
            if marker == 'bool':
                items.append((end + 0.05, '/episode_marker', T[kind](data=False)))
        spans.append((start, end))
        offset = end
    if layout != 'live':
        base_T_opt = np.asarray(logs[0].camera.base_T_camera, float)
        t0 = min(i[0] for i in items)
        base_T_link = base_T_opt @ np.linalg.inv(LINK_T_OPTICAL)
        items.append((t0, '/tf_static', _tf(t0, 'base_link', 'camera_link', base_T_link)))
        items.append((t0, '/tf_static', _tf(t0, 'camera_link', frame, LINK_T_OPTICAL)))
    items.sort(key=lambda x: x[0])
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    writer = Writer(path, version=9, storage_plugin=plugin)
    writer.open()
    conns = {}
    for t, topic, msg in items:
        if topic not in conns:
            conns[topic] = writer.add_connection(topic, msg.__msgtype__, typestore=TS)
        writer.write(conns[topic], int(round(t * 1e9)), TS.serialize_cdr(msg, msg.__msgtype__))
    writer.close()
    return spans
