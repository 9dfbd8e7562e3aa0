"""The kill -9 rest time is timed by the simulated clock (a simulator starved of the CPU, its
states arriving late in wall time, is not an arm still moving) and by a standstill position
window (REST_BAND_RAD for at least REST_WINDOW_S): chatter in the reported velocities is not
motion, a slow creep or a real move is."""
import numpy as np

from rev_ros.bench._fault_scenarios import REST_BAND_RAD, REST_SPEED_RAD_S, _rest_time, standstill_start

DT = 0.005  # the sim's joint states, 200 Hz


def _states(wall, q, qd=None):
    qd = np.zeros((len(wall), 6)) if qd is None else qd
    return [(t, np.asarray(p, float), np.asarray(v, float), 0.0) for t, p, v in zip(wall, q, qd)]


def _braking_then_still(n=200, stop_at=0.2, speed=0.5):
    stamps = DT * np.arange(n)
    q = np.zeros((n, 6))
    q[:, 3] = speed * np.minimum(stamps, stop_at)
    return stamps, q


def test_rest_counts_simulated_seconds_not_a_stall_of_the_simulator():
    stamps, q = _braking_then_still()
    wall = stamps + np.where(stamps > 0.15, 1.0, 0.0)  # the sim stalled 1 s after the kill
    rest = _rest_time(_states(wall, q), stamps, t_kill=0.1)
    # motion ends at 0.2 s; the last 5 mrad of it (10 ms at 0.5 rad/s) are inside the window
    assert 0.09 - 1e-9 <= rest <= 0.1 + 1e-9


def test_rest_is_none_while_the_arm_still_moves_and_zero_when_it_never_did():
    stamps, q = _braking_then_still(stop_at=10.0)  # still moving at the end of the record
    assert _rest_time(_states(stamps, q), stamps, t_kill=0.05) is None
    still = np.zeros((200, 6))
    assert _rest_time(_states(stamps, still), stamps, t_kill=0.05) == 0.0


def test_a_slow_creep_is_motion():
    stamps = DT * np.arange(400)
    q = np.zeros((400, 6))
    q[:, 3] = 1.5 * REST_SPEED_RAD_S * stamps  # 0.03 rad/s, never stops
    assert _rest_time(_states(stamps, q), stamps, t_kill=0.1) is None


def test_contact_chatter_in_the_velocities_is_not_motion():
    """A gripper squeezing a cube: the reported joint4 velocity jumps by +-0.06 rad/s (3x the
    old speed threshold) while the position dithers by 0.1 mrad: the arm is at rest."""
    rng = np.random.default_rng(0)
    stamps = DT * np.arange(400)
    q = np.zeros((400, 6))
    q[:, 3] = 1e-4 * rng.choice([-1.0, 1.0], size=400)
    qd = np.zeros((400, 6))
    qd[:, 3] = 0.06 * rng.choice([-1.0, 1.0], size=400)
    assert _rest_time(_states(stamps, q, qd), stamps, t_kill=0.1) == 0.0


def test_a_slip_beyond_the_window_moves_the_rest_time():
    """3 mrad of wrist slip stays at rest; a 1 cm-scale move (10 mrad) after it does not."""
    stamps = DT * np.arange(400)
    q = np.zeros((400, 6))
    q[200:, 3] = 0.003
    assert _rest_time(_states(stamps, q), stamps, t_kill=0.1) == 0.0
    q[250:, 3] = 0.003 + 2 * REST_BAND_RAD
    rest = _rest_time(_states(stamps, q), stamps, t_kill=0.1)
    assert abs(rest - (stamps[250] - stamps[20])) < 1e-9
    assert standstill_start(q) == 250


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


def test_samples_before_a_sim_reset_are_another_clock():
    """/sim/reset restarts the simulated clock: the stamps go back, and the rest time is taken
    on the clock running at the kill (the samples before the reset are not part of it)."""
    old_stamps, old_q = _braking_then_still(stop_at=10.0)  # moving fast until the reset
    stamps, q = _braking_then_still()
    wall = np.r_[old_stamps, old_stamps[-1] + 0.1 + stamps]
    rest = _rest_time(_states(wall, np.r_[old_q + 5.0, q]), list(np.r_[old_stamps + 3.0, stamps]),
                      t_kill=wall[len(old_stamps)] + 0.1)
    assert 0.09 - 1e-9 <= rest <= 0.1 + 1e-9
