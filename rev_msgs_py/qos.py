"""Named QoS profiles shared by every node (rclpy.qos classes only; no Node is created here).

| profile | reliability | durability | history | used for |
|---|---|---|---|---|
| SENSOR_DATA | best effort | volatile | keep last 5 | camera images, camera info |
| COMMANDS | reliable | volatile | keep last 10 | target poses, gripper and joint commands, referring points |
| STATE | reliable | volatile | keep last 10 | joint states, end pose |
| LATCHED | reliable | transient local | keep last 1 | markers, anchor paths, status (late joiners get the last one) |
"""
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

SENSOR_DATA = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)

COMMANDS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

STATE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

PROFILES = {'sensor_data': SENSOR_DATA, 'commands': COMMANDS, 'state': STATE, 'latched': LATCHED}


def with_liveliness(base: QoSProfile, lease_s: float) -> QoSProfile:
    """A copy of `base` with AUTOMATIC liveliness and a lease of `lease_s` s (0: `base` itself).

    The DDS layer asserts an AUTOMATIC publisher's liveliness on its own thread, so a busy
    Python executor does not lose it; a killed or crashed process does, and a subscription that
    requests a lease this short hears of it within its lease. A publisher offering a lease is
    still matched by subscriptions that request none (the default, an infinite lease); a
    subscription requesting a finite lease matches only publishers that offer one as short.
    """
    if lease_s <= 0:
        return base
    return QoSProfile(history=base.history, depth=base.depth, reliability=base.reliability,
                      durability=base.durability, liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(seconds=float(lease_s)))


def profile(name: str) -> QoSProfile:
    """Look up a profile by its lower-case name (handy for a `qos` ROS parameter).

    Args:
        name: one of 'sensor_data', 'commands', 'state', 'latched'.

    Returns:
        The named QoSProfile.

    Raises:
        KeyError: for an unknown name, listing the known ones.
    """
    try:
        return PROFILES[name]
    except KeyError:
        raise KeyError(f'unknown QoS profile {name!r}; known: {sorted(PROFILES)}') from None
