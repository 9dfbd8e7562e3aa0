"""Action layout shared by every part of the method.

One action is an (8,) vector in `base_link`:

    index   0  1  2 | 3  4  5  6  | 7
            x  y  z | qx qy qz qw | gripper
            m       | unit quat   | 1 = closed, 0 = open (binary)

Quaternions are kept on ONE hemisphere chosen per data set (the sign that agrees with a
reference quaternion), not on qw >= 0: a tool pointing down has qw ~ 0, and the qw >= 0 rule
would then flip the sign of (qx, qy, qz) between consecutive actions. `to_wire_quat` gives
the qw >= 0 form of docs/INTERFACES.md for output.
"""
import numpy as np

ACTION_DIM = 8
TRANS = slice(0, 3)
ROT = slice(3, 7)
POSE = slice(0, 7)
GRIPPER = 7
GRIPPER_THRESHOLD = 0.5

# Batch / checkpoint keys (constants, not bare strings).
OBS_IMAGE = 'obs_image'
OBS_PROPRIO = 'obs_proprio'
SEG_IMAGE = 'seg_image'
SEG_PROPRIO = 'seg_proprio'
ANCHORS = 'anchors'
SPLIT = 'split'
REF_SLOT = 'ref_slot'
HAS_REF = 'has_ref'
REF_POINT = 'ref_point'
SEGMENT = 'segment'
SEG_INDEX = 'seg_index'


def normalize_quat(q: np.ndarray) -> np.ndarray:
    """Unit quaternions.

    Args:
        q: (..., 4) xyzw.

    Returns:
        (..., 4) with norm 1 (a zero quaternion becomes identity).
    """
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    ident = np.zeros_like(q)
    ident[..., 3] = 1.0
    return np.where(n > 1e-12, q / np.maximum(n, 1e-12), ident)


def to_hemisphere(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Flip each quaternion to the hemisphere of `reference` and renormalise.

    Args:
        q: (..., 4) xyzw.
        reference: (4,) xyzw.

    Returns:
        (..., 4) unit quaternions q' = +-q with dot(q', reference) >= 0.
    """
    q = normalize_quat(q)
    sign = np.where(np.sum(q * np.asarray(reference), axis=-1, keepdims=True) < 0, -1.0, 1.0)
    return q * sign


def make_continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs along a sequence so consecutive quaternions agree (dot >= 0).

    Args:
        q: (T, 4) xyzw.

    Returns:
        (T, 4) unit quaternions, same rotations.
    """
    q = normalize_quat(q).copy()
    for t in range(1, len(q)):
        if np.dot(q[t], q[t - 1]) < 0:
            q[t] = -q[t]
    return q


def to_wire_quat(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions with qw >= 0 (docs/INTERFACES.md pose convention)."""
    q = normalize_quat(q)
    return np.where(q[..., 3:4] < 0, -q, q)


def binarize_gripper(g: np.ndarray) -> np.ndarray:
    """Gripper values to {0., 1.} with threshold 0.5 (1 = closed)."""
    return (np.asarray(g, dtype=np.float64) > GRIPPER_THRESHOLD).astype(np.float64)


def gripper_change_indices(gripper) -> np.ndarray:
    """Indices t where the binary gripper (threshold 0.5) differs from t - 1: a grasp or a release.

    Args:
        gripper: (N,) gripper values (1 = closed).

    Returns:
        (C,) int indices in 1 .. N - 1.
    """
    g = np.asarray(gripper, dtype=np.float64).ravel() > GRIPPER_THRESHOLD
    return np.flatnonzero(g[1:] != g[:-1]) + 1


def make_action(tcp: np.ndarray, gripper: np.ndarray) -> np.ndarray:
    """Stack poses and gripper into actions.

    Args:
        tcp: (..., 7) pose x y z qx qy qz qw.
        gripper: (...,) binary gripper.

    Returns:
        (..., 8) actions.
    """
    tcp = np.asarray(tcp, dtype=np.float64)
    g = binarize_gripper(gripper)[..., None]
    return np.concatenate([tcp[..., :3], normalize_quat(tcp[..., 3:7]), g], axis=-1)


def to_wire_quat_pose(poses: np.ndarray) -> np.ndarray:
    """(..., 7) poses with their quaternion put in the qw >= 0 form (translation untouched)."""
    out = np.array(poses, dtype=np.float64, copy=True)
    out[..., ROT] = to_wire_quat(out[..., ROT])
    return out
