"""rev_runtime.polled: a subscription the executor never runs, read by take_all over real DDS."""
import time

import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32

from rev_runtime.polled import PolledSubscription


@pytest.fixture
def nodes():
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    context = Context()
    rclpy.init(context=context)
    reader = rclpy.create_node('polled_reader', context=context)
    writer = rclpy.create_node('polled_writer', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(reader)
    executor.add_node(writer)
    yield reader, writer, executor
    executor.shutdown()
    reader.destroy_node()
    writer.destroy_node()
    rclpy.try_shutdown(context=context)


def _qos(depth):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def _matched(pub, executor, timeout=10.0):
    end = time.monotonic() + timeout
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    assert pub.get_subscription_count() == 1


def _wired(nodes, topic, sub_depth, raw=False):
    """A PolledSubscription on the reader and a matched publisher (depth 10) on the writer."""
    reader, writer, executor = nodes
    polled = PolledSubscription(reader, Int32, topic, _qos(sub_depth), raw=raw)
    pub = writer.create_publisher(Int32, topic, _qos(10))
    _matched(pub, executor)
    return polled, pub


def _spin(executor, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)


def test_messages_wait_for_take_all_in_order_while_the_executor_spins(nodes):
    reader, _, executor = nodes
    polled, pub = _wired(nodes, 'polled_numbers', 10)
    for i in range(5):
        pub.publish(Int32(data=i))
    _spin(executor, 0.5)  # the executor does not take them
    assert [m.data for m in polled.take_all()] == [0, 1, 2, 3, 4]
    assert polled.take_all() == []
    assert polled.topic_name == '/polled_numbers'
    assert 'polled_numbers' in {name.lstrip('/') for name, _ in reader.get_subscriber_names_and_types_by_node(
        'polled_reader', '/')}


def test_only_the_newest_depth_messages_wait_and_take_latest_gives_the_newest(nodes):
    executor = nodes[2]
    polled, pub = _wired(nodes, 'polled_burst', 3)
    for i in range(20):
        pub.publish(Int32(data=i))
    _spin(executor, 0.5)
    assert [m.data for m in polled.take_all()] == [17, 18, 19]  # KEEP_LAST 3: the older ones overwritten
    for i in range(20, 23):
        pub.publish(Int32(data=i))
    _spin(executor, 0.3)
    assert polled.take_latest().data == 22
    assert polled.take_latest() is None


def test_raw_takes_give_cdr_bytes(nodes):
    from rclpy.serialization import deserialize_message
    executor = nodes[2]
    polled, pub = _wired(nodes, 'polled_raw', 10, raw=True)
    pub.publish(Int32(data=7))
    _spin(executor, 0.3)
    raw = polled.take_latest()
    assert isinstance(raw, bytes) and deserialize_message(raw, Int32).data == 7


def test_a_failed_take_returns_nothing_and_is_reported(nodes):
    reader, _, _ = nodes
    said = []
    polled = PolledSubscription(reader, Int32, 'polled_gone', _qos(10), on_error=said.append)
    reader.destroy_subscription(polled.subscription)
    assert polled.take_all() == [] and polled.errors == 1 and len(said) == 1
