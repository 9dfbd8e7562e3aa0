"""Validation of joint_ctrl_single commands (pure numpy; the node wraps it in messages).

A command is 7 positions: joint1..joint6 in rad, then the total gripper opening in m.
Wrong length or NaN/inf is rejected; values beyond the limits are clamped and reported.
"""
from dataclasses import dataclass

import numpy as np

COMMAND_LENGTH = 7
GRIPPER_RANGE_M = (0.0, 0.08)
ARM_NAMES = ('joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6')
GRIPPER_NAMES = ('gripper', 'joint7')


class CommandError(ValueError):
    """A joint command that cannot be executed (wrong length, NaN/inf, unknown names)."""


@dataclass
class JointCommand:
    """A checked command.

    Args:
        q7: (7,) positions within the limits (rad x 6, gripper opening m).
        clamped: True when some value had to be moved inside its limit.
        message: what was clamped.
    """

    q7: np.ndarray
    clamped: bool
    message: str = ''


def _reorder(positions: np.ndarray, names) -> np.ndarray:
    """Positions in joint1..joint6, gripper order when `names` label them; else as given."""
    names = [str(n) for n in (names or [])]
    if not names:
        return positions
    if len(names) != len(positions):
        raise CommandError(f'{len(names)} names for {len(positions)} positions')
    index = {n: i for i, n in enumerate(names)}
    grip = [n for n in GRIPPER_NAMES if n in index]
    if all(n in index for n in ARM_NAMES) and grip:
        return positions[[index[n] for n in ARM_NAMES] + [index[grip[0]]]]
    return positions  # vendor-style or unknown names: positional order


def check_command(positions, lower, upper, names=None) -> JointCommand:
    """Validate and clamp one joint command.

    Args:
        positions: sequence of 7 floats.
        lower: (6,) arm joint lower limits, rad.
        upper: (6,) arm joint upper limits, rad.
        names: optional joint names (joint1..joint6 + 'gripper' reorders; others are ignored).

    Returns:
        JointCommand.

    Raises:
        CommandError: wrong length, NaN/inf, or names that disagree with the positions.
    """
    q = np.asarray(list(positions), dtype=float).ravel()
    if q.size != COMMAND_LENGTH:
        raise CommandError(f'joint command needs {COMMAND_LENGTH} positions (6 joints + gripper), got {q.size}')
    if not np.all(np.isfinite(q)):
        raise CommandError(f'joint command contains NaN or inf: {q.tolist()}')
    q = _reorder(q, names)
    lo = np.append(np.asarray(lower, dtype=float), GRIPPER_RANGE_M[0])
    hi = np.append(np.asarray(upper, dtype=float), GRIPPER_RANGE_M[1])
    clipped = np.clip(q, lo, hi)
    bad = np.flatnonzero(clipped != q)
    message = '' if not bad.size else 'clamped into limits: ' + ', '.join(
        f'{(ARM_NAMES + ("gripper",))[i]} {q[i]:.4g} -> {clipped[i]:.4g}' for i in bad)
    return JointCommand(clipped, bool(bad.size), message)
