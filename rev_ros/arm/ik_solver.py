"""Damped-least-squares inverse kinematics of the PiPER tcp on Pinocchio.

Method (one iteration, errors and Jacobian in LOCAL_WORLD_ALIGNED, i.e. base_link axes at the tcp):

    e   = [W_p (p_des - p) ; W_o log3(R_des R^T)]          weighted 6D error
    J   = [W_p J_v ; W_o J_w]                              weighted (6, 6) Jacobian, SVD U S V^T
    lam = damping_min, grown towards damping_max as s_min drops below singular_threshold
    dq  = V diag(s / (s^2 + lam^2)) U^T e                  damped pseudo-inverse step
        + (I - J^+ J) k_lim * grad(limit distance)        limit avoidance in the (damped) null space
    dq  scaled so that max |dq_i| <= step_limit             never jumps to another solution branch
    joints at a limit that dq pushes outwards are frozen and dq recomputed (one active-set pass)
    q   = clip(q + dq, lower + margin, upper - margin)     limits enforced every iteration

The best iterate (lowest weighted error) is returned, so an unreachable target yields the closest
reachable pose with `reachable=False`. The orientation weight is small so that position wins when
the orientation cannot be met (PiPER's wrist limit J5 +-70 deg); if the position is still missed,
a second pass from the best iterate with a much smaller orientation weight puts position first.
"""
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rev_ros.arm.kinematics import PiperKinematics, quat_to_matrix

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass
class IkConfig:
    """Parameters of the DLS solver.

    Args:
        position_weight: weight of the position error (per m).
        orientation_weight: weight of the orientation error (per rad); < position_weight lets
            position win when the orientation is unreachable.
        fallback_orientation_weight: orientation weight of a second pass run from the best
            iterate when the position is still missed (orientation out of reach).
        damping_min: damping far from singularities (weighted units).
        damping_max: damping added at a singularity.
        singular_threshold: smallest weighted singular value below which damping grows and
            `near_singularity` is reported.
        damping_error_scale: weighted error norm below which the singularity damping fades out.
        max_iterations: iteration cap of the main pass.
        fallback_iterations: iteration cap of the position-first pass.
        position_tolerance_m: convergence threshold on the position error, m.
        rotation_tolerance_rad: convergence threshold on the rotation error, rad.
        reach_position_m: position error up to which the target counts as reachable, m.
        reach_rotation_rad: rotation error up to which the target counts as reachable, rad.
        step_limit_rad: largest joint change per iteration, rad.
        limit_gain: gain of the null-space joint-limit avoidance term.
        joint_limit_margin_rad: solutions stay this far inside the joint limits, rad.
        stall_iterations: stop after this many iterations without improvement.
    """

    position_weight: float = 1.0
    orientation_weight: float = 0.2
    fallback_orientation_weight: float = 0.02
    damping_min: float = 1e-4
    damping_max: float = 0.05
    singular_threshold: float = 0.02
    damping_error_scale: float = 0.01
    max_iterations: int = 50
    fallback_iterations: int = 20
    position_tolerance_m: float = 1e-4
    rotation_tolerance_rad: float = 1e-3
    reach_position_m: float = 1e-3
    reach_rotation_rad: float = 0.0175
    step_limit_rad: float = 0.2
    limit_gain: float = 0.05
    joint_limit_margin_rad: float = 0.01
    stall_iterations: int = 5

    def __post_init__(self):
        if min(self.position_weight, self.orientation_weight) <= 0:
            raise ValueError('IK weights must be positive')
        if not 0 <= self.damping_min <= self.damping_max:
            raise ValueError('need 0 <= damping_min <= damping_max')
        if self.max_iterations < 1 or self.step_limit_rad <= 0:
            raise ValueError('max_iterations >= 1 and step_limit_rad > 0 required')


@dataclass
class IkResult:
    """Outcome of one solve.

    Args:
        q: (6,) joint solution (best iterate), rad.
        position_error_m: |p_des - p(q)|, m.
        rotation_error_rad: angle of R_des R(q)^T, rad.
        converged: both errors within the convergence tolerances.
        reachable: both errors within the reach tolerances.
        at_joint_limit: some joint of q sits at its (margin-shrunk) limit.
        near_singularity: weighted smallest singular value at q below the threshold.
        iterations: iterations used.
    """

    q: np.ndarray
    position_error_m: float
    rotation_error_rad: float
    converged: bool
    reachable: bool
    at_joint_limit: bool
    near_singularity: bool
    iterations: int


class IkSolver:
    """DLS IK for the tcp frame; reuses one Pinocchio data object (not thread-safe).

    Args:
        kin: the PiPER model.
        cfg: solver parameters.
    """

    def __init__(self, kin: PiperKinematics, cfg: IkConfig = None):
        self.kin = kin
        self.cfg = cfg or IkConfig()
        self.model = kin.model
        self.data = kin.model.createData()
        self.frame_id = kin.tcp_id
        margin = self.cfg.joint_limit_margin_rad
        self.lower = kin.lower + margin
        self.upper = kin.upper - margin
        self._mid = 0.5 * (kin.lower + kin.upper)
        self._range_sq = (kin.upper - kin.lower) ** 2
        c = self.cfg
        self._w = np.array([c.position_weight] * 3 + [c.orientation_weight] * 3)
        self._w_fallback = np.array([c.position_weight] * 3 + [c.fallback_orientation_weight] * 3)
        self._eye = np.eye(kin.nq)

    def _error(self, q, p_des, R_des, w):
        """Error (6,) weighted by w (6,), position error (m) and rotation error (rad) at q."""
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf[self.frame_id]
        e_pos = p_des - oMf.translation
        e_rot = pin.log3(R_des @ oMf.rotation.T)
        e = np.concatenate([e_pos, e_rot]) * w
        return e, float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))

    def _weighted_jacobian(self, q, w):
        J = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, _LWA)
        return J * w[:, None]

    def _damping(self, s_min: float, error_norm: float) -> float:
        """Damping for smallest singular value s_min and weighted error norm.

        Grows quadratically as s_min drops below the threshold (the arm slows near a
        singularity) and fades as the error drops below `damping_error_scale` so the last
        iterations still converge quickly.
        """
        c = self.cfg
        if s_min >= c.singular_threshold:
            return c.damping_min
        ratio = s_min / c.singular_threshold
        fade = min(1.0, error_norm / c.damping_error_scale)
        return float(np.sqrt(c.damping_min ** 2 + fade * (1.0 - ratio ** 2) * c.damping_max ** 2))

    def _step(self, q, e, w):
        """One damped step (6,) rad and the smallest weighted singular value at q.

        Joints sitting at a limit whose step would push them outwards are frozen (their
        Jacobian column removed) and the step recomputed, so the free joints take over the
        task instead of the clamp wasting the iteration (a one-pass active-set box constraint).
        """
        J = self._weighted_jacobian(q, w)
        dq, s_min = self._damped_step(J, q, e)
        pushing = ((q <= self.lower + 1e-9) & (dq < 0)) | ((q >= self.upper - 1e-9) & (dq > 0))
        if np.any(pushing):
            J = J.copy()
            J[:, pushing] = 0.0
            dq, _ = self._damped_step(J, q, e)
            dq[pushing] = 0.0
        biggest = np.max(np.abs(dq))
        if biggest > self.cfg.step_limit_rad:
            dq *= self.cfg.step_limit_rad / biggest
        return dq, s_min

    def _damped_step(self, J, q, e):
        """Damped pseudo-inverse step plus null-space limit avoidance, before the step cap."""
        U, s, Vt = np.linalg.svd(J)
        lam = self._damping(s[-1], float(np.linalg.norm(e)))
        gain = s / (s * s + lam * lam)
        J_pinv = (Vt.T * gain) @ U.T
        dq = J_pinv @ e
        if self.cfg.limit_gain > 0:
            grad = -(q - self._mid) / self._range_sq
            dq += (self._eye - J_pinv @ J) @ (self.cfg.limit_gain * grad)
        return dq, float(s[-1])

    def solve(self, position, quat_xyzw, q_seed) -> IkResult:
        """Joint positions putting the tcp at a pose, warm-started from q_seed.

        Args:
            position: (3,) tcp position in base_link, m.
            quat_xyzw: (4,) tcp orientation in base_link (normalised here).
            q_seed: (6,) start joint positions, rad (clipped into the limits).

        Returns:
            IkResult with the best iterate found.
        """
        p_des = np.asarray(position, dtype=float)
        R_des = quat_to_matrix(quat_xyzw)
        q = np.clip(np.asarray(q_seed, dtype=float), self.lower, self.upper)
        best, iterations = self._descend(q, p_des, R_des, self._w, self.cfg.max_iterations)
        if best[2] > self.cfg.reach_position_m:  # orientation likely out of reach: position first
            fallback, more = self._descend(best[1], p_des, R_des, self._w_fallback,
                                           self.cfg.fallback_iterations)
            iterations += more
            if fallback[2] < best[2]:
                best = fallback
        return self._result(best, iterations)

    def _descend(self, q, p_des, R_des, w, max_iterations: int):
        """At most max_iterations DLS iterations from q with error weights w (6,).

        Returns:
            ((cost, q_best (6,), position_error_m, rotation_error_rad), iterations).
        """
        c = self.cfg
        e, ep, er = self._error(q, p_des, R_des, w)
        best = (float(e @ e), q.copy(), ep, er)
        stall, it = 0, 0
        while it < max_iterations:
            if ep < c.position_tolerance_m and er < c.rotation_tolerance_rad:
                break
            dq, _ = self._step(q, e, w)
            q = np.clip(q + dq, self.lower, self.upper)
            it += 1
            e, ep, er = self._error(q, p_des, R_des, w)
            cost = float(e @ e)
            if cost < best[0] * (1.0 - 1e-6):
                best, stall = (cost, q.copy(), ep, er), 0
            else:
                stall += 1
                if stall >= c.stall_iterations:
                    break
        return best, it

    def _result(self, best, iterations: int) -> IkResult:
        _, q, ep, er = best
        c = self.cfg
        J = self._weighted_jacobian(q, self._w)
        s_min = float(np.linalg.svd(J, compute_uv=False)[-1])
        tol = 1e-6
        return IkResult(
            q=q, position_error_m=ep, rotation_error_rad=er,
            converged=bool(ep < c.position_tolerance_m and er < c.rotation_tolerance_rad),
            reachable=bool(ep <= c.reach_position_m and er <= c.reach_rotation_rad),
            at_joint_limit=bool(np.any(q <= self.lower + tol) or np.any(q >= self.upper - tol)),
            near_singularity=bool(s_min < c.singular_threshold),
            iterations=iterations)


def load_ik_config(path=None) -> IkConfig:
    """Read config/ik_solver.yaml (or `path`) into an IkConfig; unknown keys are an error."""
    import dataclasses

    import yaml

    from rev_ros.paths import config_path
    with open(path or config_path('ik_solver.yaml'), encoding='utf-8') as f:
        raw = yaml.safe_load(f) or {}
    unknown = set(raw) - {f.name for f in dataclasses.fields(IkConfig)}
    if unknown:
        raise ValueError(f'unknown IkConfig keys in {path or "config/ik_solver.yaml"}: {sorted(unknown)}')
    return IkConfig(**raw)
