"""referring_point_publisher: a planner stand-in and click-to-point relay.

* With `point` set ([x, y, z] in `frame_id`), publishes it on /referring_point (once when
  rate_hz is 0, after a subscriber has matched, else at rate_hz).
* Always relays points clicked in RViz (/clicked_point, "Publish Point" tool) to
  /referring_point; the clicked frame is kept, so policy_node must know it (extra_frames).
"""
from dataclasses import dataclass, field, fields

from geometry_msgs.msg import PointStamped
from rclpy.node import Node

from rev_msgs_py import qos, topics
from rev_msgs_py.geometry import make_point_stamped
from rev_msgs_py.params import declare_from_dataclass
from rev_ros.nodes.runner import run_node

NAME = 'referring_point_publisher'


@dataclass
class ReferringPointPublisherConfig:
    """ROS parameters of referring_point_publisher, all read at start-up.

    Args:
        point: [x, y, z] to publish, m in frame_id; [] = relay clicked points only.
        frame_id: frame of `point`.
        rate_hz: republishing rate of `point`, Hz (>= 0); 0 publishes it once, after a subscriber matched.
        clicked_topic: RViz's Publish Point input (geometry_msgs/PointStamped).
        output_topic: referring point output (geometry_msgs/PointStamped).
    """

    point: list = field(default_factory=list)
    frame_id: str = topics.BASE_FRAME
    rate_hz: float = 0.0
    clicked_topic: str = topics.CLICKED_POINT
    output_topic: str = topics.REFERRING_POINT


READ_ONLY = tuple(f.name for f in fields(ReferringPointPublisherConfig))  # read at start-up only


class ReferringPointPublisher(Node):
    """Publishes a configured point and relays clicked points."""

    def __init__(self):
        super().__init__(NAME)
        self.cfg = declare_from_dataclass(self, ReferringPointPublisherConfig(point=[]), read_only=READ_ONLY)
        self.pub = self.create_publisher(PointStamped, self.cfg.output_topic, qos.COMMANDS)
        self.create_subscription(PointStamped, self.cfg.clicked_topic, self._relay, qos.COMMANDS)
        self.sent = False
        if self.cfg.point and len(self.cfg.point) != 3:
            self.get_logger().error(f'point must have 3 values, got {list(self.cfg.point)}: not publishing')
        elif self.cfg.point:
            period = 1.0 / self.cfg.rate_hz if self.cfg.rate_hz > 0 else 0.1
            self.timer = self.create_timer(period, self._publish)

    def _publish(self):
        if self.cfg.rate_hz <= 0 and (self.sent or self.pub.get_subscription_count() == 0):
            return
        self.pub.publish(make_point_stamped(self.cfg.point, self.cfg.frame_id, self.get_clock().now().to_msg()))
        if not self.sent:
            self.get_logger().info(f'published referring point {list(self.cfg.point)} in {self.cfg.frame_id}')
        self.sent = True

    def _relay(self, msg: PointStamped):
        self.pub.publish(msg)
        p = msg.point
        self.get_logger().info(f'relayed clicked point ({p.x:.3f}, {p.y:.3f}, {p.z:.3f}) in {msg.header.frame_id!r}')


def main(args=None):
    """Entry point of `ros2 run rev_ros referring_point_publisher`."""
    return run_node(NAME, __doc__, ReferringPointPublisherConfig(), ReferringPointPublisher, args)


if __name__ == '__main__':
    raise SystemExit(main())
