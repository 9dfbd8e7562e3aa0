"""PolledSubscription: a subscription whose messages the node takes when it needs them.

An rclpy executor wakes once for every message of an ordinary subscription, and each wake-up
costs far more in Python than the message itself; taken by a timer, a message costs a fraction
of that (`rev bench executor`, docs/BENCHMARKS.md). The arm's 200 Hz joint states and joint
commands are read that way where a periodic loop uses them anyway (the sim's physics tick,
ik_node's command loop, policy_node's joint-state timer).

The subscription is an ordinary one of the node (remappable, listed by `ros2 node info`, with
the QoS given), in a callback group the executor never runs; its messages wait in the DDS
reader's history (KEEP_LAST `depth` of the profile: older ones are overwritten) until
`take_all()` reads them, oldest first.
"""
from rclpy.callback_groups import CallbackGroup

MAX_LATEST_ROUNDS = 4  # take_latest reads at most this many batches more after a full one


class _NeverExecuted(CallbackGroup):
    """A callback group whose entities the executor never waits on nor runs."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def _unused(_msg) -> None:
    """The callback rclpy requires; never called (the group is never executed)."""


class PolledSubscription:
    """A subscription of `node` read by `take_all()` instead of a callback.

    Args:
        node: the rclpy Node that owns it (destroyed with it).
        msg_type: message class.
        topic: topic name (remappable like any of the node's).
        qos_profile: its QoS; the history depth bounds how many messages wait between takes.
        raw: take CDR bytes instead of message objects (deserialised only where needed).
        on_error: called with the exception of a take that failed (the node's throttled
            warning), unless the node's context is shut down (a take at shutdown fails: quiet).
    """

    def __init__(self, node, msg_type, topic: str, qos_profile, raw: bool = False, on_error=None):
        self.depth = int(qos_profile.depth)
        self.subscription = node.create_subscription(msg_type, topic, _unused, qos_profile,
                                                     callback_group=_NeverExecuted(), raw=raw)
        self.errors = 0  # takes that raised (a sample that could not be deserialised)
        self.on_error = on_error
        self._context_ok = node.context.ok

    @property
    def topic_name(self) -> str:
        """The resolved topic name (after remapping)."""
        return self.subscription.topic_name

    def take_all(self) -> list:
        """The messages received since the last call, oldest first (at most 2 x depth: what is
        still waiting after that is taken next time). Never raises: a take that fails (a
        destroyed node, a sample that does not deserialise) ends the list, counts in `errors`
        and goes to `on_error`."""
        sub, out = self.subscription, []
        for _ in range(2 * max(self.depth, 1)):
            try:
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
            except Exception as err:  # noqa: BLE001 - InvalidHandle at shutdown, or a bad sample
                self.errors += 1
                if self.on_error is not None and self._context_ok():
                    self.on_error(err)
                break
            if got is None:
                break
            out.append(got[0])
        return out

    def take_latest(self):
        """The newest message received since the last take, or None (the older ones are dropped)."""
        taken = self.take_all()
        for _ in range(MAX_LATEST_ROUNDS):  # a full batch: newer ones may be waiting (a flood: bounded)
            if len(taken) < 2 * max(self.depth, 1):
                break
            taken = self.take_all() or taken
        return taken[-1] if taken else None
