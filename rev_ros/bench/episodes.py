"""Consecutive episodes through the full stack: task success, one /sim/reset + /rev/reset after another.

sim_bridge_node, ik_node, policy_node and recorder_node run in one namespace (over real DDS, as
`_fault_episodes.launch_stack` starts them) for the whole run; every episode resets the sim
(the arm teleports to its start pose while ik_node still commands the last one), then the
policy, publishes the scene's via point and waits for `done`. Figures: successes, the episode
wall times, and the machine load. This is what `rev demo` does once, repeated in one stack.
"""
import json
import os
import tempfile
import time
from pathlib import Path

from rev_ros.bench._fault_episodes import EPISODE_TIMEOUT_S, EpisodeDriver, launch_stack, stack_ready
from rev_ros.bench._fault_rig import fresh_namespace
from rev_ros.bench._fault_scenarios import STARTUP_S, shut_down


def add_arguments(parser) -> None:
    """Options of `rev bench episodes`."""
    parser.add_argument('--task', default='pick_place')
    parser.add_argument('--seed', type=int, default=1000, help='scene seed of every episode')
    parser.add_argument('--episodes', type=int, default=10)
    parser.add_argument('--checkpoint', default=None, help='policy checkpoint (default: the bundled one)')
    parser.add_argument('--pause', type=float, default=3.0, help='seconds between one episode and the next reset')
    parser.add_argument('--logs', default=None, help='folder for node logs (default: a temp folder)')


def run(args) -> int:
    """Entry of `rev bench episodes`."""
    from rev_ros.demo.episode import sample_via_point
    from rev_ros.paths import checkpoint_path
    checkpoint = args.checkpoint or str(checkpoint_path(args.task))
    point = sample_via_point(args.task, args.seed)[0]
    logs = Path(args.logs) if args.logs else Path(tempfile.mkdtemp(prefix='rev_episodes_'))
    ns, load_start, start = fresh_namespace('episodes'), os.getloadavg(), time.perf_counter()
    procs = launch_stack(ns, logs, checkpoint, args.task, args.seed)
    driver = EpisodeDriver(ns)
    episodes = []
    try:
        if not driver.wait_for(lambda: stack_ready(driver), 2 * STARTUP_S, list(procs.values())):
            raise SystemExit(f'rev bench episodes: the stack did not start; logs in {logs}')
        for k in range(args.episodes):
            driver.spin_for(args.pause)
            t0 = time.monotonic()
            started = driver.start_episode(point)
            done = started and driver.wait_for(lambda: driver.state() == 'done', EPISODE_TIMEOUT_S,
                                               list(procs.values()))
            driver.spin_for(1.5)  # the arm settles, the last task status arrives
            episodes.append({'episode': k, 'done': bool(done), 'success': driver.success(),
                             'wall_s': round(time.monotonic() - t0, 1),
                             'object_position': driver.task_status.get('object_position')})
            outcome = 'success' if driver.success() else 'FAILED'
            print(f'episode {k}: {outcome} ({episodes[-1]["wall_s"]} s)', flush=True)
    finally:
        stopped = shut_down(list(procs.values()), driver)
    figures = {'task': args.task, 'seed': args.seed, 'checkpoint': checkpoint, 'episodes': episodes,
               'successes': f'{sum(e["success"] for e in episodes)}/{len(episodes)}',
               'exit_codes': stopped['exit_codes'], 'problem_lines': sum(map(len, stopped['problems'].values())),
               'machine': {'cpus': os.cpu_count(), 'load_avg_start': load_start, 'load_avg_end': os.getloadavg()},
               'wall_s': round(time.perf_counter() - start, 1), 'logs': str(logs)}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=2, default=str))
    shown = ('successes', 'exit_codes', 'problem_lines', 'machine', 'wall_s')
    print(json.dumps({k: figures[k] for k in shown}, indent=2))
    print(f'written: {out}')
    return 0
