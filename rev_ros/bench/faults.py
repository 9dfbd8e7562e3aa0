"""Fault tolerance of the arm-side nodes: long hostile fuzzing, signal stops and kill -9 over DDS.

The long version of test/test_fault_*.py: `--messages` mixed valid / hostile messages on every
subscribed topic of ik_node, sim_bridge_node, recorder_node and policy_node (the latter in the
full stack: referring points and paths, images, joint states); `--rounds` rounds that start the
three nodes together and stop them mid-work with SIGINT / SIGTERM (alternating); one kill -9
mid-motion of the target source, ik_node and sim_bridge_node each. In the full stack
(`_fault_episodes`, the bundled pick_place checkpoint, seed 1000): `--policy-rounds` SIGINT /
SIGTERM stops of policy_node mid-episode, and one kill -9 mid-episode of each of its four
nodes, restarted, followed by an episode (/sim/reset + /rev/reset) that must succeed. Figures: node exits,
traceback lines, NaN commands, limit violations of ik_node's joint_ctrl_single stream (position,
velocity, acceleration by finite differences at 200 Hz with 2 % tolerance, gripper range and
speed), clean signal stops, time to rest after a kill, and the machine load while it ran.
"""
import json
import os
import tempfile
import time
from pathlib import Path

from rev_ros.bench._fault_episodes import STACK, kill_mid_episode, policy_signal_rounds
from rev_ros.bench._fault_rig import VIOLATION_KEYS
from rev_ros.bench._fault_scenarios import (SYSTEM, VICTIMS, fuzz_ik_node, fuzz_policy_node, fuzz_recorder,
                                            fuzz_sim_bridge, kill_and_recover, signal_rounds)

MESSAGES_PER_S = 170  # per topic: 10,000 messages take about a minute


def add_arguments(parser) -> None:
    """Options of `rev bench faults`."""
    parser.add_argument('--messages', type=int, default=10_000, help='messages per subscribed topic')
    parser.add_argument('--rounds', type=int, default=50, help='signal rounds (all three nodes each)')
    parser.add_argument('--policy-rounds', type=int, default=50,
                        help='SIGINT / SIGTERM stops of policy_node mid-episode (full stack)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the message generator')
    parser.add_argument('--no-kill', action='store_true', help='skip the kill -9 scenarios')
    parser.add_argument('--logs', default=None, help='folder for node logs (default: a temp folder)')


def _fuzz(n: int, seed: int, logs) -> dict:
    seconds = max(5.0, n / MESSAGES_PER_S)
    runs = {'ik_node': fuzz_ik_node(n, seed, logs, seconds),
            'sim_bridge_node': fuzz_sim_bridge(n, seed + 1, logs, seconds),
            'recorder_node': fuzz_recorder(n, seed + 2, logs, seconds),
            'policy_node': fuzz_policy_node(n, seed + 3, logs, seconds)}
    out = {}
    for name, r in runs.items():
        sent = r.get('sent', {})
        out[name] = {'messages': sum(sum(k.values()) for k in sent.values()),
                     'hostile': sum(v for k in sent.values() for kind, v in k.items() if kind != 'valid'),
                     'per_topic': {t: sum(k.values()) for t, k in sent.items()},
                     'exited': int(not r['alive']), 'exit_code_after_sigint': r['exit_codes'][name],
                     'traceback_lines': len(r['problems'][name]), 'problems': r['problems'][name][:5]}
    out['ik_node']['commands'] = runs['ik_node']['commands']
    out['ik_node']['stale_status_words'] = runs['ik_node']['stale_status_words']
    out['sim_bridge_node'].update(states=runs['sim_bridge_node']['states'],
                                  bad_states=runs['sim_bridge_node']['bad_states'])
    pol = runs['policy_node']
    out['policy_node'].update(commands=pol['commands'], targets=pol['targets'], bad_targets=pol['bad_targets'],
                              states_seen=pol['states_seen'])
    rec = runs['recorder_node']
    out['recorder_node'].update(bag_readable=rec['bag_readable'], skipped_when_read=rec.get('skipped'))
    return out


def _episodes(args, logs) -> dict:
    """policy_node signal rounds and kill -9 mid-episode of each stack node (full stack)."""
    from rev_ros.demo.episode import sample_via_point
    from rev_ros.paths import checkpoint_path
    checkpoint, point = checkpoint_path('pick_place'), sample_via_point('pick_place', 1000)[0]
    out = {'policy_signals': policy_signal_rounds(args.policy_rounds, logs, checkpoint, point)}
    out['policy_signals']['arm_nodes'].pop('logs', None)
    if not args.no_kill:
        out['kill_9'] = {v: kill_mid_episode(v, logs, checkpoint, point) for v in STACK}
        for k in out['kill_9'].values():
            k.pop('logs', None)
    return out


def _totals(fuzz: dict, signals: dict, kills: dict, episodes: dict) -> dict:
    ep_kills = episodes.get('kill_9', {})
    streams = [fuzz['ik_node']['commands'], fuzz['policy_node']['commands']] + [
        k['commands'] for k in list(kills.values()) + list(ep_kills.values()) if 'commands' in k]
    pol = episodes['policy_signals']
    return {
        'node_exits': sum(f['exited'] for f in fuzz.values()),
        'tracebacks': sum(f['traceback_lines'] for f in fuzz.values())
        + sum(len(f['problems']) for f in signals['failures'])
        + sum(len(lines) for k in list(kills.values()) + list(ep_kills.values())
              for lines in k.get('problems', {}).values())
        + sum(len(f.get('problems', [])) for f in pol['failures']),
        'kill_9_exit_codes_nonzero': sum(code != 0 for k in kills.values()
                                         for code in k.get('exit_codes', {}).values()),
        'nan_commands': sum(c['nan'] for c in streams),
        'limit_violations': {k: sum(c[k] for c in streams) for k in VIOLATION_KEYS if k != 'nan'},
        'clean_signal_stops': {**{n: f'{signals["clean"][n]}/{signals["rounds"]}' for n in SYSTEM},
                               'policy_node': f'{pol["clean"]}/{pol["rounds"]}'},
        'kill_9_mid_episode': {v: {'rest_s': k.get('rest_s'), 'episode_continued': k.get('episode_continued'),
                                   'episode_after_restart': k.get('episode_after_restart'),
                                   'exit_codes_nonzero': sum(c != 0 for c in k.get('exit_codes', {}).values())}
                               for v, k in ep_kills.items()},
    }


def run(args) -> int:
    """Entry of `rev bench faults`."""
    logs = Path(args.logs) if args.logs else Path(tempfile.mkdtemp(prefix='rev_faults_'))
    start, load_start = time.perf_counter(), os.getloadavg()
    fuzz = _fuzz(args.messages, args.seed, logs)
    signals = signal_rounds(args.rounds, logs, work_s=0.5)
    kills = {} if args.no_kill else {v: kill_and_recover(v, logs) for v in VICTIMS}
    for k in kills.values():
        k.pop('logs', None)
    episodes = _episodes(args, logs)
    figures = {'totals': _totals(fuzz, signals, kills, episodes), 'fuzz': fuzz, 'signals': signals,
               'kill_9': kills, 'full_stack': episodes,
               'machine': {'cpus': os.cpu_count(), 'load_avg_start': load_start,
                           'load_avg_end': os.getloadavg()},
               'wall_s': round(time.perf_counter() - start, 1), 'logs': str(logs),
               'messages_per_topic': args.messages, 'seed': args.seed}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=2, default=str))
    print(json.dumps({'totals': figures['totals'], 'machine': figures['machine'], 'wall_s': figures['wall_s'],
                      'kill_9_rest_s': {v: k.get('rest_s') for v, k in kills.items()}}, indent=2))
    print(f'written: {out}')
    return 0
