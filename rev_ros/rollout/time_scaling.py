"""Time scaling of a commanded segment so that the arm, not only the plan, passes its end.

A fine segment runs at the control period dt (1/30 s per target). Near a referring anchor a
steered plan can ask for more than the arm can do (a 17 cm out-and-back spike in 0.5 s): the
servo then lags and cuts the corner. `time_scale` stretches the segment in time, never in
space: each step gets the duration its Cartesian speed and its joint speeds need

    tau_n = max(dt, |dx_n| / v_max, max_j |dq_nj| / qd_max_j),   dq_n = J(q)^+ [dx_n; dtheta_n]

and the path is resampled at dt over the longer duration (positions linear, quaternions
normalised-linear between the planned poses), so the last target is still exactly the anchor.
`dwell` targets holding the anchor follow, so the tracking lag closes before the path turns.
The stretch is capped (`max_stretch` times the planned duration): a point the arm cannot reach
(2 m up, say) would otherwise slow the segment for a motion that never happens (44x, 27 s).
"""
import numpy as np


def _rotation_step(q0, q1) -> np.ndarray:
    """Rotation vector (3,) rad taking unit quaternion q0 to q1 (x y z w)."""
    x0, y0, z0, w0 = q0
    x1, y1, z1, w1 = q1
    # q1 * conj(q0)
    w = w1 * w0 + x1 * x0 + y1 * y0 + z1 * z0
    v = np.array([x1 * w0 - w1 * x0 - y1 * z0 + z1 * y0,
                  y1 * w0 - w1 * y0 - z1 * x0 + x1 * z0,
                  z1 * w0 - w1 * z0 - x1 * y0 + y1 * x0])
    if w < 0:
        w, v = -w, -v
    s = np.linalg.norm(v)
    return np.zeros(3) if s < 1e-12 else v * (2.0 * np.arctan2(s, w) / s)


def step_durations(poses: np.ndarray, dt: float, max_speed: float, jacobian_pinv=None,
                   max_joint_speed=None) -> np.ndarray:
    """(n,) seconds each step of `poses` (n + 1, 7) needs within the limits (at least dt).

    Args:
        poses: (n + 1, 7) start pose then the n targets, x y z qx qy qz qw (m).
        dt: control period, s.
        max_speed: tcp speed limit, m/s.
        jacobian_pinv: (6, 6) pseudo-inverse of the tcp Jacobian (linear, angular rows) at
            the current joints, or None to check the Cartesian speed only.
        max_joint_speed: (6,) joint speed limits, rad/s (with jacobian_pinv).
    """
    dx = np.diff(poses[:, :3], axis=0)
    tau = np.maximum(dt, np.linalg.norm(dx, axis=1) / max_speed)
    if jacobian_pinv is not None:
        for n in range(len(dx)):
            twist = np.concatenate([dx[n], _rotation_step(poses[n, 3:], poses[n + 1, 3:])])
            dq = np.abs(jacobian_pinv @ twist)
            tau[n] = max(tau[n], float(np.max(dq / np.asarray(max_joint_speed))))
    return tau


def _pose_at(poses: np.ndarray, times: np.ndarray, t: float) -> np.ndarray:
    n = int(np.clip(np.searchsorted(times, t) - 1, 0, len(poses) - 2))
    a = (t - times[n]) / max(times[n + 1] - times[n], 1e-12)
    p = (1 - a) * poses[n, :3] + a * poses[n + 1, :3]
    q1 = poses[n + 1, 3:] if np.dot(poses[n, 3:], poses[n + 1, 3:]) >= 0 else -poses[n + 1, 3:]
    q = (1 - a) * poses[n, 3:] + a * q1
    q = q / np.linalg.norm(q)
    return np.concatenate([p, q if q[3] >= 0 else -q])


def time_scale(start_pose, targets: list, dt: float, max_speed: float, jacobian_pinv=None,
               max_joint_speed=None, dwell: int = 0, max_stretch: float = float('inf')) -> list:
    """Stretch `targets` [(pose7, opening_m), ...] in time where they are too fast.

    The positions and the final pose are kept (the last target is returned unchanged);
    a segment within the limits comes back as it was, plus `dwell` copies of its last target.

    Args:
        start_pose: (7,) pose the segment starts from.
        targets: the segment's targets at dt.
        dt: control period, s.
        max_speed: tcp speed limit, m/s.
        jacobian_pinv, max_joint_speed: see step_durations.
        dwell: copies of the last target appended.
        max_stretch: the scaled segment lasts at most this many times len(targets) * dt.

    Returns:
        [(pose7, opening_m), ...] with at least len(targets) + dwell entries and at most
        ceil(max_stretch * len(targets)) + dwell.
    """
    if not targets:
        return []
    poses = np.vstack([np.asarray(start_pose, dtype=float)[None]] + [np.asarray(p, float)[None] for p, _ in targets])
    tau = step_durations(poses, dt, max_speed, jacobian_pinv, max_joint_speed)
    count = len(targets)
    cap = float(max_stretch) * count * dt
    if np.sum(tau) > cap:  # an unreachable point: stretch no further than the cap, evenly
        tau = tau * (cap / float(np.sum(tau)))
    total = float(np.sum(tau))
    if total > count * dt * (1 + 1e-9):
        times = np.concatenate([[0.0], np.cumsum(tau)])
        count = int(np.ceil(total / dt - 1e-9))
        out = []
        for m in range(1, count):
            t = m * total / count
            n = int(np.clip(np.searchsorted(times, t) - 1, 0, len(targets) - 1))
            out.append((_pose_at(poses, times, t), targets[n][1]))
        out.append(targets[-1])
    else:
        out = list(targets)
    return out + [(targets[-1][0], targets[-1][1])] * int(dwell)
