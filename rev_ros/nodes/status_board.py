"""StatusBoard: a node's state and its recent warnings, one entry per kind.

A warning stays on the board for `hold_s` seconds (so a rejection published at 10 Hz is still
visible to someone looking at the status a few seconds later), and each kind has its own log
throttle, so one kind of warning never hides another.
"""
import time
from dataclasses import dataclass, field


@dataclass
class StatusBoard:
    """State + warnings by kind, with per-kind log throttling.

    Args:
        hold_s: seconds a warning stays in the status after it was last raised.
        throttle_s: at most one log line per kind in this many seconds.
        clock: monotonic time source, s (injectable for tests).
    """

    hold_s: float = 5.0
    throttle_s: float = 1.0
    clock: object = time.monotonic
    state: str = 'waiting_for_inputs'
    note: str = ''   # what the user can do in this state (shown after the state)
    _warnings: dict = field(default_factory=dict)   # kind -> (time_s, text)
    _logged: dict = field(default_factory=dict)     # kind -> time_s of the last log line

    def warn(self, kind: str, text: str) -> bool:
        """Record a warning; True when it should be logged now (its kind's throttle elapsed)."""
        now = self.clock()
        self._warnings[kind] = (now, text)
        if now - self._logged.get(kind, -float('inf')) >= self.throttle_s:
            self._logged[kind] = now
            return True
        return False

    def clear(self, kind: str) -> None:
        """Forget the warning of one kind (e.g. when its cause went away)."""
        self._warnings.pop(kind, None)

    def active(self) -> dict:
        """{kind: text} of the warnings raised in the last hold_s seconds, newest last."""
        now = self.clock()
        self._warnings = {k: v for k, v in self._warnings.items() if now - v[0] <= self.hold_s}
        return {k: text for k, (_, text) in sorted(self._warnings.items(), key=lambda kv: kv[1][0])}

    def level(self) -> str:
        """'warn' while any warning is active, else 'ok'."""
        return 'warn' if self.active() else 'ok'

    def message(self) -> str:
        """The newest active warning, or the state (and its note) when there is none."""
        warnings = self.active()
        if warnings:
            return list(warnings.values())[-1]
        return f'{self.state}: {self.note}' if self.note else self.state
