"""Typed errors raised when an incoming message is malformed.

All derive from `MessageError(ValueError)`, so a node can catch one type, publish a status and
log a throttled warning instead of crashing.
"""


class MessageError(ValueError):
    """A message failed validation; the text names the offending field and value."""


class NonFiniteError(MessageError):
    """A numeric field holds NaN or infinity."""


class OutOfRangeError(MessageError):
    """A numeric field is finite but far beyond any meaningful magnitude (e.g. 1e200 m)."""


class FrameError(MessageError):
    """A header.frame_id is empty or not one of the frames the receiver knows."""


class ImageFormatError(MessageError):
    """An Image's encoding is unsupported or its step / size / data length disagree."""


class JointStateError(MessageError):
    """A JointState has missing joint names or arrays of inconsistent length."""
