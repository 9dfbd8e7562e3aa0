"""Conversions between builtin_interfaces/Time stamps and float seconds."""
import math

from builtin_interfaces.msg import Time

NANOSECONDS_PER_SECOND = 1_000_000_000


def stamp_to_seconds(stamp: Time) -> float:
    """Seconds (float) of a builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_to_stamp(seconds: float) -> Time:
    """builtin_interfaces/Time for a non-negative time in seconds (rounded to the nanosecond).

    Raises:
        ValueError: for a negative or non-finite time.
    """
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f'stamp seconds must be finite and >= 0, got {seconds!r}')
    total = int(round(seconds * NANOSECONDS_PER_SECOND))
    sec, nanosec = divmod(total, NANOSECONDS_PER_SECOND)
    return Time(sec=sec, nanosec=nanosec)


def as_stamp(stamp) -> Time:
    """Normalise an optional stamp argument.

    Args:
        stamp: None (zero time), float seconds, a builtin_interfaces/Time, or anything with
            `to_msg()` returning one (an rclpy.time.Time from `node.get_clock().now()`).

    Returns:
        A builtin_interfaces/Time.
    """
    if stamp is None:
        return Time()
    if isinstance(stamp, Time):
        return stamp
    if hasattr(stamp, 'to_msg'):
        return stamp.to_msg()
    return seconds_to_stamp(float(stamp))
