"""Hostile-message fuzzing of the arm-side nodes over real DDS (issue 11 fault suite).

A seeded generator sends >= 2,000 mixed valid / hostile messages on every subscribed topic of
ik_node (targets, gripper commands, joint states), sim_bridge_node (joint commands) and
recorder_node (joint states, commands, images). No node may exit or print a traceback, and
every joint_ctrl_single message of ik_node must stay within the position, velocity and
acceleration limits (finite differences at the command rate, 2 % tolerance) and the gripper
speed of the URDF. `rev bench faults` runs the long version.
"""
import pytest

from rev_ros.bench._fault_rig import VIOLATION_KEYS
from rev_ros.bench._fault_scenarios import fuzz_ik_node, fuzz_policy_node, fuzz_recorder, fuzz_sim_bridge

pytestmark = [pytest.mark.ros, pytest.mark.slow]

N_PER_TOPIC = 2000
SEED = 11


def _assert_clean(result, name):
    assert result['started'], f'{name} never started: see {result["logs"][name]}'
    assert result['alive'], f'{name} exited under fuzzing: see {result["logs"][name]}'
    assert result['exit_codes'][name] == 0, result
    assert not result['problems'][name], result['problems'][name][:5]
    for topic, kinds in result['sent'].items():
        assert sum(kinds.values()) >= N_PER_TOPIC, (topic, kinds)
        assert len(kinds) > 3, f'{topic}: the mix is not mixed: {kinds}'


def test_ik_node_survives_fuzzing_and_its_commands_stay_within_limits(tmp_path):
    result = fuzz_ik_node(N_PER_TOPIC, SEED, tmp_path, seconds=12.0)
    _assert_clean(result, 'ik_node')
    commands = result['commands']
    print('ik_node under fuzzing:', commands)
    assert commands['messages'] > 1000, 'the command stream should keep flowing'
    assert {k: commands[k] for k in VIOLATION_KEYS} == {k: 0 for k in VIOLATION_KEYS}, commands
    assert commands['peak_velocity_ratio'] > 0.1, 'the valid targets should really move the arm'
    assert 'target stream stale' in result['stale_status_words']


def test_sim_bridge_survives_fuzzed_joint_commands(tmp_path):
    result = fuzz_sim_bridge(N_PER_TOPIC, SEED, tmp_path, seconds=6.0)
    _assert_clean(result, 'sim_bridge_node')
    assert result['states'] > 500 and result['bad_states'] == 0, result


def test_recorder_survives_fuzzing_and_its_bag_reads_back(tmp_path):
    result = fuzz_recorder(N_PER_TOPIC, SEED, tmp_path, seconds=6.0)
    _assert_clean(result, 'recorder_node')
    assert result['bag_readable'], result.get('bag_error')
    assert result['joint_states_read'] > 0 and result['skipped'], result


def test_policy_node_survives_fuzzing_in_the_full_stack(tmp_path):
    """policy_node (with the sim bridge and ik_node) under >= 2,000 mixed messages on each of its
    subscriptions: no exit, no traceback, every target finite and inside the workspace box,
    every joint command within the limits."""
    result = fuzz_policy_node(N_PER_TOPIC, SEED, tmp_path, seconds=12.0)
    for name in ('policy_node', 'ik_node', 'sim_bridge_node'):
        _assert_clean(result, name)
    print('policy_node under fuzzing:', {k: result[k] for k in ('targets', 'bad_targets', 'states_seen')},
          result['commands'])
    assert result['targets'] > 100, 'the target stream should keep flowing'
    assert result['bad_targets'] == 0, result['bad_target_examples']
    commands = result['commands']
    assert commands['messages'] > 1000
    assert {k: commands[k] for k in VIOLATION_KEYS} == {k: 0 for k in VIOLATION_KEYS}, commands
    assert 'running' in result['states_seen']   # the valid points did start an episode
