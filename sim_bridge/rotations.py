"""Small rotation helpers on numpy (quaternions x y z w, w >= 0; matrices (3, 3))."""
import numpy as np


def canonical(quat) -> np.ndarray:
    """Unit quaternion (4,) with w >= 0."""
    q = np.asarray(quat, dtype=float)
    q = q / np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def matrix_to_quat(R) -> np.ndarray:
    """Rotation matrix (3, 3) -> unit quaternion (4,) x y z w, w >= 0."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    return canonical(q)


def quat_to_matrix(quat) -> np.ndarray:
    """Unit quaternion (4,) x y z w -> rotation matrix (3, 3)."""
    x, y, z, w = canonical(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def slerp(q0, q1, s: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions at fraction s in [0, 1] (shortest arc)."""
    q0, q1 = canonical(q0), canonical(q1)
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        return canonical(q0 + s * (q1 - q0))
    theta = np.arccos(d)
    return canonical((np.sin((1 - s) * theta) * q0 + np.sin(s * theta) * q1) / np.sin(theta))


def min_jerk(s: float) -> float:
    """Quintic (minimum-jerk) time scaling 10 s^3 - 15 s^4 + 6 s^5 on [0, 1]."""
    s = min(max(float(s), 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
