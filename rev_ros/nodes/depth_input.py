"""Depth stream of policy_node for `encoder.type: points` checkpoints.

Subscribes `camera/depth/image_raw` (32FC1 m, or 16UC1 mm as a RealSense's
aligned_depth_to_color/image_raw, 0 = no reading) and `camera/color/camera_info` (relative
names, remappable), at any resolution whose camera_info has the same size. The extrinsics
base_T_camera are the transform of camera_info's frame_id among the node's known frames
(`extra_frames` + `extra_frame_poses`, e.g. camera_color_optical_frame with the camera pose),
so the node needs no tf listener. The observation gets the latest
depth image and a CameraModel; `hold_reason` says when the stream is stale or unusable, and
the node holds the arm like a stale camera until it returns.
"""
import time

import numpy as np
from sensor_msgs.msg import CameraInfo, Image

from rev_msgs_py import qos, topics
from rev_msgs_py.camera_info import camera_info_to_intrinsics
from rev_msgs_py.errors import MessageError
from rev_msgs_py.image import DEPTH_ENCODINGS, depth_to_metres, image_to_numpy
from rev_ros.rollout.episode_log import CameraModel

HOLD_STATE = 'holding_stale_depth'


class DepthInput:
    """Latest depth image + camera model of a node.

    Args:
        node: the rclpy Node that owns the subscriptions (its `_warn(text, key)` reports).
        frames: callable returning the node's {frame: base_T_frame (4, 4)}.
        timeout_s: callable returning the staleness limit, s (the node's camera_timeout_s).
    """

    def __init__(self, node, frames, timeout_s):
        self.node, self.frames, self.timeout_s = node, frames, timeout_s
        self.depth, self.camera, self.last_time = None, None, None
        self.k, self.size, self.frame_id = None, None, ''
        node.create_subscription(Image, topics.DEPTH_IMAGE, self._on_depth, qos.SENSOR_DATA)
        node.create_subscription(CameraInfo, topics.COLOR_CAMERA_INFO, self._on_info, qos.SENSOR_DATA)

    def _on_info(self, msg: CameraInfo):
        try:
            k, w, h, _ = camera_info_to_intrinsics(msg)
        except MessageError as err:
            self.node._warn(f'camera_info rejected: {err}', key='camera_info')
            return
        self.k, self.size, self.frame_id = k, (w, h), msg.header.frame_id

    def _on_depth(self, msg: Image):
        if msg.encoding not in DEPTH_ENCODINGS:
            self.node._warn(f'depth image rejected: encoding {msg.encoding!r}, expected 32FC1 (m) or 16UC1 (mm)',
                            key='depth')
            return
        try:
            depth = depth_to_metres(image_to_numpy(msg), msg.encoding)
        except MessageError as err:
            self.node._warn(f'depth image rejected: {err}', key='depth')
            return
        if self.k is None:
            return  # no camera_info yet: hold_reason reports it
        if depth.shape != (self.size[1], self.size[0]):
            self.node._warn(f'depth image rejected: {depth.shape[1]}x{depth.shape[0]} px, camera_info is '
                            f'{self.size[0]}x{self.size[1]} (use a depth stream aligned to that camera)', key='depth')
            return
        base_T_camera = self.frames().get(self.frame_id)
        if base_T_camera is None:
            return
        self.depth = depth
        self.camera = CameraModel(self.size[0], self.size[1], self.k, np.asarray(base_T_camera), self.frame_id)
        self.last_time = time.monotonic()

    def hold_reason(self) -> tuple:
        """(HOLD_STATE, text) while the depth stream is missing, stale or unusable, else ('', '')."""
        timeout = self.timeout_s()
        if self.last_time is not None and time.monotonic() - self.last_time <= timeout:
            return '', ''
        if self.k is not None and self.frame_id not in self.frames():
            return HOLD_STATE, (f'depth frame {self.frame_id!r} unknown: add it to extra_frames + '
                                'extra_frame_poses (the camera pose in base_link); holding the arm')
        return HOLD_STATE, f'no depth image with camera_info for {timeout} s: holding the arm'
