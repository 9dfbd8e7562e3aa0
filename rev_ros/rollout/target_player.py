"""`TargetPlayer`: what policy_node needs of whatever plays its target stream.

`rev_ros.nodes.stream_process.StreamThread` (a thread of the node's process) and
`StreamProcess` (a child process) satisfy it structurally. Both run a
`rev_ros.rollout.stream_player.StreamPlayer`, whose commands (module docstring there) are what
`send` takes; the node's `TargetStream` hands its queue changes to `send` as its sink.
"""
from typing import Protocol, runtime_checkable


@runtime_checkable
class TargetPlayer(Protocol):
    """Publishes one queued target per control tick and reports what went out."""

    @property
    def scheduling(self) -> str:
        """How the streaming thread is scheduled ('SCHED_FIFO ...' or the normal scheduler)."""

    @property
    def last_seq(self) -> int:
        """Sequence number of the target streamed last (-1: none)."""

    @property
    def streamed(self) -> int:
        """Targets streamed so far."""

    @property
    def dry_ticks(self) -> int:
        """Ticks with nothing to stream while a plan was coming."""

    def send(self, command) -> None:
        """Hand the player one command (a tuple, see rev_ros.rollout.stream_player)."""

    def check(self, streaming: bool) -> None:
        """Called at the control rate; `streaming` is True while a target is due every tick."""

    def stop(self) -> None:
        """Stop streaming for good."""
