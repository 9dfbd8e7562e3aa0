"""A stand-in for policy_node's target stream, in its own process (the fault scenarios kill it).

Streams the fault rig's 5 cm circle of tcp targets on `rev/target_pose` (relative to its
namespace) at 30 Hz and, like policy_node, holds a publisher on `rev/target_stream_alive` that
offers an AUTOMATIC DDS liveliness lease of `lease_s` (policy_node's target_liveliness_s). The circle's phase is
time.time() - `t0` (parameters), so a restarted streamer continues the same circle.

    python -m rev_ros.bench._target_streamer --ros-args -r __ns:=/ns -p t0:=<time.time()> -p lease_s:=0.1
"""
import time
from dataclasses import dataclass

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from std_msgs.msg import Empty

from rev_msgs_py import qos, topics
from rev_ros.arm import robot
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.bench import _fault_messages as fm
from rev_ros.nodes.runner import run_node

RATE_HZ = 30.0


@dataclass
class StreamerConfig:
    """Args:
        t0: time.time() at which the circle starts, s.
        lease_s: DDS liveliness lease the publisher offers, s (0: none).
    """

    t0: float = 0.0
    lease_s: float = 0.1


class TargetStreamer(Node):
    """Publishes fm.circle_point(time.time() - t0) at RATE_HZ with the home orientation."""

    def __init__(self):
        super().__init__('target_streamer')
        self.t0 = float(self.declare_parameter('t0', time.time()).value)
        lease = float(self.declare_parameter('lease_s', StreamerConfig.lease_s).value)
        self.quat = PiperKinematics().fk(robot.HOME_Q).quaternion_xyzw
        self.pub = self.create_publisher(PoseStamped, topics.TARGET_POSE, qos.COMMANDS)
        self.alive = self.create_publisher(Empty, topics.TARGET_STREAM_ALIVE, qos.with_liveliness(qos.COMMANDS, lease))
        self.create_timer(1.0 / RATE_HZ, self._tick)

    def _tick(self) -> None:
        msg = fm._pose(fm.circle_point(time.time() - self.t0), self.quat)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)


def main(args=None):
    return run_node('target_streamer', __doc__, StreamerConfig(), TargetStreamer, args)


if __name__ == '__main__':
    raise SystemExit(main())
