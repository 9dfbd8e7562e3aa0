"""kill -9 of ik_node mid-episode: the two ik_node processes' command streams are checked each on
its own, split by the commands' stamps. `rev bench faults` (2026-12-18, beside a CI run) split at
the number of commands the driver had taken at the kill; it still had the dead process's last
commands queued, the sim was reset before the restarted ik_node was up, and the junction of the
two processes (0.87 rad, 93x the velocity limit) was counted as one command jump."""
import types

import numpy as np

from rev_ros.bench._fault_episodes import _commanding_since, _worst_stream
from rev_ros.bench._fault_rig import violation_total

HOME = np.array([0.0, 1.2, -1.2, 0.0, 1.1, 0.0, 0.08])
RATE = 200.0


def _ramp(start, n, speed=0.5, joint=1):
    q = np.tile(start, (n, 1))
    q[:, joint] += speed * np.arange(n) / RATE
    return list(q)


def _record(t_kill=10.0, t_restart=12.0, restarted_at=HOME, n=100):
    """Old process moving until the kill, the restarted one from `restarted_at` (another pose)."""
    old = _ramp(HOME + [0.1, 0.3, 0.7, 0, -0.9, 0, -0.03], n)
    new = _ramp(restarted_at, n, joint=2)
    stamps = list(t_kill - (n - np.arange(n)) / RATE) + list(t_restart + np.arange(n) / RATE)
    commands = [(s, q) for s, q in zip(stamps, old + new)]
    return types.SimpleNamespace(commands=commands, command_stamps=stamps)


def test_the_two_processes_are_split_where_the_stamps_cross_the_kill():
    rec = _record()
    assert violation_total(_worst_stream(rec, t_kill_wall=10.0)) == 0
    # one stream through the junction is the jump the old split counted
    assert _worst_stream(rec)['velocity'] == 1


def test_a_jump_inside_the_restarted_process_is_still_counted():
    rec = _record()
    rec.commands[150] = (rec.commands[150][0], rec.commands[150][1] + [0, 0, 0.5, 0, 0, 0, 0])
    assert _worst_stream(rec, t_kill_wall=10.0)['velocity'] == 2  # there and back


def test_the_next_episode_waits_for_a_command_of_the_restarted_ik_node():
    rec = _record()
    driver = types.SimpleNamespace(rec=rec)
    assert _commanding_since(driver, 11.5)
    rec.command_stamps = rec.command_stamps[:100]  # only the killed process's commands so far
    assert not _commanding_since(driver, 11.5)
    assert not _commanding_since(types.SimpleNamespace(rec=types.SimpleNamespace(command_stamps=[])), 0.0)
