"""robot_state: /robot_description and TF of the PiPER for the real arm (the sim bridge does both
for the simulated one), so RViz can show the robot next to the policy's markers.

Publishes `robot_description` (std_msgs/String, latched: the project's URDF) and, where tf2_msgs
is importable (a full ROS 2 install; it has no PyPI wheel), the transform base_link -> every link
of the arm computed by Pinocchio from `joint_states` on /tf, and base_link -> the camera's
optical frame on /tf_static (`camera_pose`: x y z qx qy qz qw). Without tf2_msgs it says once
that TF is off and still serves the description.
"""
from dataclasses import dataclass, field, fields

import numpy as np
import pinocchio as pin
from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rev_msgs_py import qos, topics
from rev_msgs_py.errors import MessageError
from rev_msgs_py.joint_state import joint_positions
from rev_msgs_py.params import declare_from_dataclass
from rev_ros.arm import robot
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.nodes.runner import run_node

NAME = 'robot_state'


@dataclass
class RobotStateConfig:
    """robot_state parameters, all read at start-up.

    Args:
        joint_states_topic: measured joints input (sensor_msgs/JointState, joint1..joint6).
        description_topic: URDF output (std_msgs/String, latched).
        base_frame: parent frame of every transform.
        camera_frame: the camera's optical frame on /tf_static; '' = no camera transform.
        camera_pose: base_T_camera as x y z (m) qx qy qz qw (unit quaternion).
    """

    joint_states_topic: str = topics.JOINT_STATES
    description_topic: str = 'robot_description'
    base_frame: str = topics.BASE_FRAME
    camera_frame: str = topics.CAMERA_OPTICAL_FRAME
    camera_pose: list = field(default_factory=lambda: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])


READ_ONLY = tuple(f.name for f in fields(RobotStateConfig))  # read once at start-up: a change needs a restart


def link_transforms(kin: PiperKinematics, q, base_frame: str, stamp) -> list:
    """TransformStamped base_frame -> every body frame of the arm model for joints q (6,) rad."""
    pin.framesForwardKinematics(kin.model, kin.data, np.asarray(q, dtype=float))
    out = []
    for fid, frame in enumerate(kin.model.frames):
        if frame.type != pin.FrameType.BODY or frame.name == base_frame:
            continue
        oMf = kin.data.oMf[fid]
        quat = pin.Quaternion(oMf.rotation).coeffs()
        out.append(make_transform(base_frame, frame.name, oMf.translation, quat, stamp))
    return out


def make_transform(parent: str, child: str, position, quat_xyzw, stamp) -> TransformStamped:
    """geometry_msgs/TransformStamped parent -> child (m, quaternion x y z w)."""
    t = TransformStamped()
    t.header.frame_id, t.header.stamp, t.child_frame_id = parent, stamp, child
    tr, r = t.transform.translation, t.transform.rotation
    tr.x, tr.y, tr.z = (float(v) for v in position)
    r.x, r.y, r.z, r.w = (float(v) for v in quat_xyzw)
    return t


class RobotState(Node):
    """Latched URDF, and TF from joint states when tf2_msgs is there."""

    def __init__(self):
        super().__init__(NAME)
        self.cfg = declare_from_dataclass(self, RobotStateConfig(), read_only=READ_ONLY)
        self.kin = PiperKinematics()
        self.create_publisher(String, self.cfg.description_topic, qos.LATCHED).publish(
            String(data=robot.urdf_path().read_text()))
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            self.get_logger().info('TF is off: tf2_msgs is not importable (it has no PyPI wheel); '
                                   'robot_description is published, TF needs a full ROS 2 install')
            return
        self.tf_message = TFMessage
        self.tf_pub = self.create_publisher(TFMessage, '/tf', 100)
        static = self.create_publisher(TFMessage, '/tf_static', qos.LATCHED)
        if self.cfg.camera_frame and len(self.cfg.camera_pose) == 7:
            pose = np.asarray(self.cfg.camera_pose, dtype=float)
            static.publish(TFMessage(transforms=[make_transform(
                self.cfg.base_frame, self.cfg.camera_frame, pose[:3], pose[3:] / np.linalg.norm(pose[3:]),
                self.get_clock().now().to_msg())]))
        self.create_subscription(JointState, self.cfg.joint_states_topic, self._on_joint_state, qos.STATE)

    def _on_joint_state(self, msg: JointState):
        try:
            q = joint_positions(msg, robot.ARM_JOINTS)
        except MessageError:
            return
        if np.all(np.isfinite(q)) and np.all(np.abs(q) < 10.0):
            self.tf_pub.publish(self.tf_message(transforms=link_transforms(
                self.kin, q, self.cfg.base_frame, msg.header.stamp)))


def main(args=None):
    """Entry point of `ros2 run rev_ros robot_state`."""
    return run_node(NAME, __doc__, RobotStateConfig(), RobotState, args)


if __name__ == '__main__':
    raise SystemExit(main())
