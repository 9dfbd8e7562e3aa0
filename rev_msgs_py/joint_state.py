"""sensor_msgs/JointState <-> numpy, looked up by joint name (order-independent)."""
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from rev_msgs_py.errors import JointStateError, NonFiniteError, OutOfRangeError
from rev_msgs_py.time import as_stamp

MAX_ABS_VALUE = 1e6  # rad, m, rad/s...: larger joint values are garbage, not measurements


def _check_lengths(msg: JointState) -> None:
    n = len(msg.name)
    if len(msg.position) != n:
        raise JointStateError(f'joint_state has {n} names but {len(msg.position)} positions')
    for field in ('velocity', 'effort'):
        size = len(getattr(msg, field))
        if size not in (0, n):
            raise JointStateError(f'joint_state has {n} names but {size} {field} values (expected 0 or {n})')
    if len(set(msg.name)) != n:
        duplicates = sorted({x for x in msg.name if list(msg.name).count(x) > 1})
        raise JointStateError(f'joint_state repeats joint names {duplicates}')


def _indices(msg: JointState, names) -> list:
    index = {name: i for i, name in enumerate(msg.name)}
    missing = [name for name in names if name not in index]
    if missing:
        raise JointStateError(f'joint_state lacks joints {missing}; it has {list(msg.name)}')
    return [index[name] for name in names]


def _values(msg: JointState, field: str, names) -> np.ndarray:
    _check_lengths(msg)
    idx = _indices(msg, names)
    values = np.asarray(getattr(msg, field), dtype=float)
    if values.size == 0:
        return np.zeros(len(idx))
    out = values[idx]
    if not np.all(np.isfinite(out)):
        raise NonFiniteError(f'joint_state.{field} must be finite for {list(names)}, got {out.tolist()}')
    if np.any(np.abs(out) > MAX_ABS_VALUE):
        raise OutOfRangeError(f'joint_state.{field} must stay within +-{MAX_ABS_VALUE:g} for {list(names)}, '
                              f'got up to {np.max(np.abs(out)):.3g}')
    return out


def joint_positions(msg: JointState, names) -> np.ndarray:
    """Positions of the named joints, in the order of `names`.

    Args:
        msg: sensor_msgs/JointState (its joint order does not matter; extra joints are ignored).
        names: sequence of joint names wanted.

    Returns:
        (len(names),) float64, rad for revolute and m for prismatic joints.

    Raises:
        JointStateError: a wanted name is missing, names repeat, or the position / velocity /
            effort arrays have inconsistent lengths.
        NonFiniteError: a wanted position is NaN or inf.
        OutOfRangeError: a wanted position is beyond +-1e6 (e.g. 1e30).
    """
    return _values(msg, 'position', names)


def joint_velocities(msg: JointState, names) -> np.ndarray:
    """Velocities of the named joints in the order of `names` (zeros when velocity is empty).

    Args:
        msg: sensor_msgs/JointState.
        names: sequence of joint names wanted.

    Returns:
        (len(names),) float64 in rad/s or m/s.

    Raises:
        JointStateError, NonFiniteError: as joint_positions.
    """
    return _values(msg, 'velocity', names)


def build_joint_state(names, positions, velocities=None, stamp=None, efforts=None) -> JointState:
    """Build a JointState.

    Args:
        names: sequence of N joint names.
        positions: (N,) rad or m.
        velocities: optional (N,) rad/s or m/s (left empty when None).
        stamp: None, float seconds or builtin_interfaces/Time.
        efforts: optional (N,) effort values (left empty when None).

    Returns:
        sensor_msgs/JointState with an empty frame_id.

    Raises:
        JointStateError: an array length differs from len(names).
    """
    names = [str(n) for n in names]
    msg = JointState(header=Header(stamp=as_stamp(stamp)), name=names)
    for field, values in (('position', positions), ('velocity', velocities), ('effort', efforts)):
        if values is None:
            continue
        values = np.asarray(values, dtype=float).ravel()
        if values.size != len(names):
            raise JointStateError(f'{len(names)} joint names but {values.size} {field} values')
        setattr(msg, field, values.tolist())
    return msg
