"""What RViz needs to show the simulated arm: /robot_description and, where tf2_msgs exists, TF.

`robot_description` (std_msgs/String, latched) carries the project's URDF. The link transforms
(every URDF link of the arm relative to base_link, from the physics state) go on /tf and the
camera's optical frame on /tf_static. tf2_msgs has no PyPI wheel, so on a PyPI-only install TF
is off and the node says so once; a full ROS install has it.
"""
import numpy as np
import pybullet as p
from geometry_msgs.msg import TransformStamped
from std_msgs.msg import String

from rev_msgs_py import qos

DESCRIPTION_TOPIC = 'robot_description'


def link_poses(world) -> dict:
    """{link name: (position (3,), quaternion xyzw (4,))} of every arm link in base_link, m.

    The robot's base sits at the origin of the PyBullet world, so world = base_link.
    """
    c, robot = world.client, world.robot
    poses = {}
    for j in range(p.getNumJoints(robot, physicsClientId=c)):
        name = p.getJointInfo(robot, j, physicsClientId=c)[12].decode()
        state = p.getLinkState(robot, j, computeForwardKinematics=True, physicsClientId=c)
        poses[name] = (np.asarray(state[4], dtype=float), np.asarray(state[5], dtype=float))
    return poses


def make_transform(parent: str, child: str, position, quat_xyzw, stamp) -> TransformStamped:
    """A geometry_msgs/TransformStamped parent -> child (m, unit quaternion x y z w)."""
    t = TransformStamped()
    t.header.frame_id, t.header.stamp, t.child_frame_id = parent, stamp, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (float(v) for v in position)
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = (float(v) for v in quat_xyzw)
    return t


def matrix_to_quat(R) -> np.ndarray:
    """(3, 3) rotation matrix -> unit quaternion x y z w (w >= 0)."""
    R = np.asarray(R, dtype=float)
    w = np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2.0
    x = np.copysign(np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2.0, R[2, 1] - R[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2.0, R[0, 2] - R[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2.0, R[1, 0] - R[0, 1])
    q = np.array([x, y, z, w])
    return q / np.linalg.norm(q)


class DescriptionPublisher:
    """Publishes the URDF once (latched) and, when tf2_msgs is importable, the arm's TF.

    Args:
        node: the bridge's rclpy Node.
        world: the SimWorld (its URDF file and physics state).
        base_frame: parent frame of every transform.
        camera_frame: optical frame of the camera (static transform from world.camera).
    """

    def __init__(self, node, world, base_frame: str, camera_frame: str):
        self.node, self.world, self.base_frame, self.camera_frame = node, world, base_frame, camera_frame
        self.pub = node.create_publisher(String, DESCRIPTION_TOPIC, qos.LATCHED)
        self.pub.publish(String(data=world.urdf.read_text()))
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            self.tf_message = None
            node.get_logger().info('TF is off: tf2_msgs is not importable (it has no PyPI wheel); '
                                   'on a full ROS 2 install the bridge publishes /tf and /tf_static')
            return
        self.tf_message = TFMessage
        self.tf_pub = node.create_publisher(TFMessage, '/tf', 100)
        self.static_pub = node.create_publisher(TFMessage, '/tf_static', qos.LATCHED)
        self.publish_static(node.get_clock().now().to_msg())

    def camera_transform(self, stamp) -> TransformStamped:
        """base_frame -> camera optical frame, from the camera's exact extrinsics."""
        T = self.world.camera.base_T_camera
        return make_transform(self.base_frame, self.camera_frame, T[:3, 3], matrix_to_quat(T[:3, :3]), stamp)

    def link_transforms(self, stamp) -> list:
        """base_frame -> every arm link, from the physics state."""
        return [make_transform(self.base_frame, name, pos, quat, stamp)
                for name, (pos, quat) in link_poses(self.world).items() if name != self.base_frame]

    def publish_static(self, stamp) -> None:
        """The camera pose on /tf_static (only with tf2_msgs)."""
        if self.tf_message is not None:
            self.static_pub.publish(self.tf_message(transforms=[self.camera_transform(stamp)]))

    def tf_wanted(self) -> bool:
        """True when /tf can be published (tf2_msgs) and some subscription reads it."""
        return self.tf_message is not None and self.tf_pub.get_subscription_count() > 0

    def publish_tf(self, stamp) -> None:
        """The link transforms on /tf (only with tf2_msgs, and while /tf has a subscriber)."""
        if self.tf_wanted():
            self.tf_pub.publish(self.tf_message(transforms=self.link_transforms(stamp)))
