"""Status reports as diagnostic_msgs/DiagnosticStatus, used by every node that reports status.

`values` carry machine-readable details as strings (e.g. {'k': '7', 'reason': 'unreachable'}).
"""
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN,
          'error': DiagnosticStatus.ERROR, 'stale': DiagnosticStatus.STALE}
LEVEL_NAMES = {v: k for k, v in LEVELS.items()}  # keys are one-byte `bytes`, as the message stores them


def _format_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


def make_status(name: str, level: str, message: str, values=None, hardware_id: str = '') -> DiagnosticStatus:
    """Build a status message.

    Args:
        name: reporter, e.g. 'policy_node'.
        level: 'ok', 'warn', 'error' or 'stale'.
        message: one human-readable line.
        values: optional {key: value}; values become strings (bool -> 'true'/'false',
            float -> 6 significant digits).
        hardware_id: optional hardware identifier.

    Returns:
        diagnostic_msgs/DiagnosticStatus.

    Raises:
        ValueError: unknown level.
    """
    if level not in LEVELS:
        raise ValueError(f'status level must be one of {sorted(LEVELS)}, got {level!r}')
    pairs = [KeyValue(key=str(k), value=_format_value(v)) for k, v in (values or {}).items()]
    return DiagnosticStatus(level=LEVELS[level], name=name, message=message,
                            hardware_id=hardware_id, values=pairs)


def status_values(msg: DiagnosticStatus) -> dict:
    """{key: value} (both str) of a status message."""
    return {kv.key: kv.value for kv in msg.values}


def status_level(msg: DiagnosticStatus) -> str:
    """Level name ('ok', 'warn', 'error', 'stale') of a status message."""
    raw = msg.level if isinstance(msg.level, bytes) else bytes([int(msg.level)])
    return LEVEL_NAMES.get(raw, f'level {raw[0]}')
