"""FK(IK(x)) round trip of the DLS solver on random reachable tcp poses, plus its edge cases."""
import numpy as np
import pinocchio as pin
import pytest

from rev_ros.arm import robot
from rev_ros.arm.ik_solver import IkConfig, IkSolver
from rev_ros.arm.kinematics import PiperKinematics

N_POSES = 500
SEED_NOISE_RAD = 0.15
SAMPLE_MARGIN_RAD = 0.02


@pytest.fixture(scope='module')
def kin():
    return PiperKinematics()


@pytest.fixture(scope='module')
def solver(kin):
    return IkSolver(kin, IkConfig())


def _pose_errors(kin, q, position, rotation):
    pose = kin.fk(q)
    return (float(np.linalg.norm(pose.position - position)),
            float(np.linalg.norm(pin.log3(pose.rotation.T @ rotation))))


def test_round_trip_random_reachable_poses(kin, solver):
    rng = np.random.default_rng(1234)
    good = 0
    for _ in range(N_POSES):
        q_true = rng.uniform(kin.lower + SAMPLE_MARGIN_RAD, kin.upper - SAMPLE_MARGIN_RAD)
        pose = kin.fk(q_true)
        seed = q_true + rng.uniform(-SEED_NOISE_RAD, SEED_NOISE_RAD, 6)
        result = solver.solve(pose.position, pose.quaternion_xyzw, seed)
        assert kin.within_limits(result.q)
        ep, er = _pose_errors(kin, result.q, pose.position, pose.rotation)
        assert ep == pytest.approx(result.position_error_m, abs=1e-9)
        if ep < 1e-3 and er < np.radians(1.0):
            good += 1
            assert result.reachable
    assert good >= 0.99 * N_POSES


def test_unreachable_target_returns_closest_reachable(kin, solver):
    far = np.array([0.0, 0.9, 0.3])  # 0.9 m from the base axis, reach is about 0.75 m
    result = solver.solve(far, [0, 0, 0, 1], robot.HOME_Q)
    assert not result.reachable and not result.converged
    assert kin.within_limits(result.q)
    reached = kin.fk(result.q).position
    # the best iterate points at the target: much closer than the start
    assert np.linalg.norm(reached - far) < np.linalg.norm(kin.fk(robot.HOME_Q).position - far) - 0.2
    assert result.position_error_m == pytest.approx(np.linalg.norm(reached - far), abs=1e-9)


def test_position_wins_over_unreachable_orientation(kin, solver):
    # straight down far out is blocked by the J5 limit; the tcp position must still be met closely
    target = np.array([0.5, 0.0, 0.12])
    down = [1.0, 0.0, 0.0, 0.0]  # tool z pointing down (180 deg about x)
    result = solver.solve(target, down, robot.HOME_Q)
    assert result.position_error_m < 0.01
    assert result.rotation_error_rad > 0.05  # the orientation really is out of reach


def test_joint_limits_respected_and_reported(kin, solver):
    q = kin.upper.copy() - 0.02
    q[[1, 2]] = [1.5, -1.5]
    target = kin.fk(q)
    result = solver.solve(target.position + [0.0, 0.0, -0.2], target.quaternion_xyzw, q)
    assert kin.within_limits(result.q)
    assert np.all(result.q <= kin.upper - solver.cfg.joint_limit_margin_rad + 1e-9)


def test_no_branch_flip_near_base_axis(kin, solver):
    # targets crossing close to the base z axis must not swing joint1 by ~90 deg in one solve
    q = np.array([0.3, 1.9, -1.0, 0.0, 0.6, 0.0])
    for step in range(40):
        pose = kin.fk(q)
        nudged = pose.position + np.array([-0.005, 0.0, 0.0])
        result = solver.solve(nudged, pose.quaternion_xyzw, q)
        assert abs(result.q[0] - q[0]) < np.radians(45), f'joint1 jumped at step {step}'
        q = result.q


def test_warm_start_is_fast_and_few_iterations(kin, solver):
    rng = np.random.default_rng(7)
    q = robot.HOME_Q.copy()
    iterations = []
    for _ in range(200):
        q_next = np.clip(q + rng.normal(0.0, 0.01, 6), kin.lower + 0.05, kin.upper - 0.05)
        pose = kin.fk(q_next)
        result = solver.solve(pose.position, pose.quaternion_xyzw, q)
        assert result.converged
        iterations.append(result.iterations)
        q = result.q
    assert np.percentile(iterations, 99) <= 4
