"""policy_node stopped by SIGINT / SIGTERM in the middle of an episode (issue 11, item 4): exit code
0 and no traceback or abort ('terminate called ...') in every stop, 1 per signal here (`rev bench
faults` runs 50, `--policy-rounds`).

The sim bridge and the IK node keep running across rounds; each round starts a fresh
policy_node, starts an episode with a referring point (the node waits in `ready` until then),
lets it plan and stream for half a second and signals it (`_fault_episodes.policy_signal_rounds`).
"""
import pytest

pytest.importorskip('rclpy')
from rev_ros.bench._fault_episodes import policy_signal_rounds  # noqa: E402
from rev_ros.demo.episode import sample_via_point  # noqa: E402
from rev_ros.paths import checkpoint_path  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ROUNDS = 2  # SIGINT, SIGTERM


def test_policy_node_stops_cleanly_mid_episode(tmp_path):
    point = sample_via_point('pick_place', 1000)[0]
    result = policy_signal_rounds(ROUNDS, tmp_path, checkpoint_path('pick_place'), point)
    assert result['failures'] == []
    assert result['clean'] == ROUNDS
    assert set(result['arm_nodes']['exit_codes'].values()) == {0}
    assert not any(result['arm_nodes']['problems'].values())
