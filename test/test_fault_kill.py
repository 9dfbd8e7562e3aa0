"""kill -9 mid-motion (issue 11): the arm is at rest within 0.5 s, every command stays within the
limits, and the killed part, restarted, takes over without a jump.

sim_bridge_node and ik_node track a circle of targets streamed by the test. The victim is
ik_node or sim_bridge_node; or a separate target streamer offering policy_node's DDS liveliness
lease (ik_node's stale timeout raised to 1 s, so only its liveliness watch can stop the arm
within 0.5 s), while the test goes on publishing the circle until the restart, as policy_node's
stream process does for up to about 0.1 s after a kill -9 of the node (ik_node ignores targets
from a streamer whose liveliness it lost; without that, this case fails); or a /sim/reset
teleports the arm home while ik_node holds (the command ramps there, no jump). The killed
policy_node is test_fault_episode.py (the real node mid-episode); `rev bench faults` also runs
the stand-in 'target_source' victim here.
"""
import pytest

from rev_ros.bench._fault_rig import VIOLATION_KEYS
from rev_ros.bench._fault_scenarios import DISCONTINUITIES, kill_and_recover

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REST_WITHIN_S = 0.5


@pytest.mark.parametrize('victim', [v for v in DISCONTINUITIES if v != 'target_source'])
def test_kill_9_mid_motion(tmp_path, victim):
    result = kill_and_recover(victim, tmp_path)
    print(victim, {k: v for k, v in result.items() if k not in ('logs', 'problems')})
    _print_node_logs(tmp_path)  # pytest shows them when an assertion below fails
    commands = result['commands']
    assert not any(result['problems'].values()), result['problems']  # a traceback first: it explains the rest
    assert {k: commands[k] for k in VIOLATION_KEYS} == {k: 0 for k in VIOLATION_KEYS}, commands
    if victim == 'sim_reset':  # the arm teleported home while ik_node held elsewhere
        assert 'reset to task' in result['reset_reply'] and 'ramping the command' in result['resync_status']
    elif victim != 'sim_bridge_node':
        assert result['rest_s'] is not None and result['rest_s'] <= REST_WITHIN_S, (
            {k: result.get(k) for k in ('rest_s', 'command_rest_s', 'driver_lag_s')})
    if victim == 'target_process':  # ik_node's stale timeout was 1 s: the liveliness watch stopped it
        assert 'liveliness' in result['stop_reason'], result['stop_reason']
    if victim == 'ik_node':
        assert result['restart_jump_rad'] < 0.01, 'a restarted ik_node must start where the arm is'
    assert result['recovered'], f'tcp {1000 * result["tracking_error_m"]:.1f} mm off the circle'
    assert all(code == 0 for code in result['exit_codes'].values()), result['exit_codes']


def _print_node_logs(folder, lines: int = 15) -> None:
    """The last `lines` lines of every node log of the scenario (the killed process's too)."""
    for log in sorted(folder.glob('*.log')):
        tail = log.read_text(errors='replace').splitlines()[-lines:]
        print(f'--- {log.name}', *tail, sep='\n')
