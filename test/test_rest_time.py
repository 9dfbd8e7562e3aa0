"""The kill -9 rest time is timed by the simulated clock: a simulator starved of the CPU (its
states arrive late, in wall time) is not an arm still moving."""
import numpy as np

from rev_ros.bench._fault_scenarios import REST_SPEED_RAD_S, _rest_time


def _states(wall, speeds):
    return [(t, np.zeros(6), np.full(6, v), 0.0) for t, v in zip(wall, speeds)]


def test_rest_counts_simulated_seconds_not_a_stall_of_the_simulator():
    speeds = [0.5, 0.5, 0.3, 0.1, 0.0, 0.0, 0.0]
    stamps = [0.0, 0.005, 0.010, 0.015, 0.020, 0.025, 0.030]
    wall = [0.0, 0.005, 0.010, 1.000, 1.005, 1.010, 1.015]  # the sim stalled 1 s after the kill
    assert abs(_rest_time(_states(wall, speeds), stamps, t_kill=0.005) - 0.010) < 1e-9


def test_rest_is_none_while_the_arm_still_moves_and_zero_when_it_never_did():
    stamps = [0.0, 0.1, 0.2, 0.3]
    moving = _states(stamps, [0.5, 0.5, 0.5, 2 * REST_SPEED_RAD_S])
    assert _rest_time(moving, stamps, t_kill=0.05) is None
    still = _states(stamps, [0.0] * 4)
    assert _rest_time(still, stamps, t_kill=0.05) == 0.0


def test_command_rest_is_timed_by_the_commands_own_stamps():
    """ik_node's side of the same measure: the last moving command, by its stamp, after the kill
    (received late or not)."""
    from rev_ros.bench._fault_scenarios import _command_rest_time
    q = [np.full(7, v) for v in (0.0, 0.01, 0.02, 0.025, 0.025, 0.025)]  # 2 rad/s, braking, rest
    stamps = [10.000, 10.005, 10.010, 10.015, 10.020, 10.025]
    commands = [(99.0, c) for c in q]  # all taken at once, long after
    assert abs(_command_rest_time(commands, stamps, t_kill_wall=10.004) - 0.011) < 1e-9
    assert _command_rest_time(commands, stamps, t_kill_wall=10.016) == 0.0
    assert _command_rest_time(commands, stamps, t_kill_wall=11.0) is None
