"""SIGINT / SIGTERM mid-work: every arm-side node exits 0 without a traceback (issue 11, items 4-5).

Each round starts sim_bridge_node, ik_node and recorder_node together in a fresh namespace
(the sim drives ik_node, which tracks streamed targets; the recorder records an episode), and
signals all three mid-work: 2 rounds with SIGINT and 2 with SIGTERM, so each node is stopped
4 times (`rev bench faults` runs 50 rounds). Their logs must hold no traceback and no
'context is invalid' line.
"""
import signal

import pytest

from rev_ros.bench._fault_scenarios import SYSTEM, signal_rounds

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ROUNDS_PER_SIGNAL = 2


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_nodes_stop_cleanly_mid_work(tmp_path, sig):
    result = signal_rounds(ROUNDS_PER_SIGNAL, tmp_path, work_s=0.5, signals=(sig,))
    details = [(f['round'], f['signal'], f['node'], f['exit_code'], f['problems'],
                open(f['log']).read()[-1500:]) for f in result['failures']]
    assert result['failures'] == [], details
    assert result['clean'] == {n: ROUNDS_PER_SIGNAL for n in SYSTEM}
