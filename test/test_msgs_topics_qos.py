"""Topic names, QoS profiles, stamps, and the rclpy-free import rule of rev_msgs_py."""
import subprocess
import sys

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.time import Time as RosTime

from rev_msgs_py import qos, topics
from rev_msgs_py.time import as_stamp, seconds_to_stamp, stamp_to_seconds


def test_topic_names_are_unique_and_valid():
    names = {k: v for k, v in vars(topics).items()
             if k.isupper() and isinstance(v, str) and not k.endswith('_FRAME')}
    assert len(set(names.values())) == len(names)
    for value in names.values():
        assert value and ' ' not in value and not value.endswith('/')
    assert topics.REFERRING_POINT == 'referring_point'  # relative: follows the node's namespace
    assert topics.JOINT_CTRL_SINGLE == 'joint_ctrl_single'  # relative, like the vendor driver


def test_sensor_profile_matches_ros_standard():
    p = qos.SENSOR_DATA
    ref = qos_profile_sensor_data
    assert (p.reliability, p.durability, p.history, p.depth) == (
        ref.reliability, ref.durability, ref.history, ref.depth)
    assert p.reliability == ReliabilityPolicy.BEST_EFFORT and p.depth == 5


def test_command_state_latched_profiles():
    for p in (qos.COMMANDS, qos.STATE):
        assert p.reliability == ReliabilityPolicy.RELIABLE and p.depth == 10
        assert p.history == HistoryPolicy.KEEP_LAST and p.durability == DurabilityPolicy.VOLATILE
    p = qos.LATCHED
    assert (p.reliability, p.durability, p.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 1)
    assert qos.profile('latched') is qos.LATCHED
    with pytest.raises(KeyError, match='bogus'):
        qos.profile('bogus')


def test_stamp_conversions():
    stamp = seconds_to_stamp(12.000000007)
    assert (stamp.sec, stamp.nanosec) == (12, 7)
    assert stamp_to_seconds(stamp) == pytest.approx(12.000000007, abs=1e-12)
    assert stamp_to_seconds(as_stamp(None)) == 0.0
    assert as_stamp(stamp) is stamp
    assert as_stamp(RosTime(seconds=4, nanoseconds=5)) == seconds_to_stamp(4.000000005)  # via to_msg()
    with pytest.raises(ValueError, match='-1'):
        seconds_to_stamp(-1.0)


def test_package_never_imports_node_machinery():
    code = ('import sys, rev_msgs_py; '
            'bad = [m for m in ("rclpy.node", "rclpy.executors") if m in sys.modules]; '
            'print(bad); sys.exit(1 if bad else 0)')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr
