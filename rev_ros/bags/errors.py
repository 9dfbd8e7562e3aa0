"""Typed errors for bags that cannot be turned into an episode; each names the bag and why."""
from pathlib import Path


class BagError(Exception):
    """A bag could not be read as a ReV episode.

    Args:
        path: the bag directory (or file) at fault.
        reason: what is wrong, in words.
    """

    def __init__(self, path, reason: str):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f'bag {self.path}: {reason}')


class CorruptBagError(BagError):
    """The storage file or metadata is missing, truncated or not a rosbag2 file."""


class MissingTopicError(BagError):
    """A topic the episode needs is absent or empty."""


class WrongRobotError(BagError):
    """The joint names are not the PiPER's (a bag from another robot)."""


class BadMessageError(BagError):
    """A message is malformed (unsupported image encoding, inconsistent array sizes, ...)."""
