"""Fault scenarios of the whole stack mid-episode (sim_bridge_node, ik_node, policy_node,
recorder_node in one namespace): kill -9 of one node, restart, and an episode that succeeds
after it; SIGINT / SIGTERM of policy_node while it plans and streams.

Used by `rev bench faults` (long versions) and test/test_fault_episode.py,
test/test_policy_node_signals.py (short ones). Every process a scenario starts is stopped
whatever happens; node logs are scanned for tracebacks (`_fault_rig.PROBLEM_MARKERS`).
"""
import signal
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped

from rev_msgs_py import qos, topics
from rev_msgs_py.geometry import make_point_stamped
from rev_msgs_py.status import status_values
from rev_ros.bench._fault_rig import Driver, fresh_namespace, launch, worst_violations
from rev_ros.bench._fault_scenarios import STARTUP_S, _command_rest_time, _rest_time, shut_down

STACK = ('sim_bridge_node', 'ik_node', 'policy_node', 'recorder_node')
EPISODE_TIMEOUT_S = 150.0  # one pick_place episode through the nodes on a loaded 2-core machine
MOVING_RAD_S = 0.05  # the arm counts as moving mid-episode above this joint speed
REST_HOLD_S = 0.5  # simulated s at rest that count as "at rest for good" after a kill
SETTLE_MAX_S = 6.0  # wall s after a kill to wait for that on a loaded machine


class EpisodeDriver(Driver):
    """Driver that also runs episodes: the referring point, the two resets, policy and task status."""

    def __init__(self, ns: str):
        super().__init__(ns)
        n = self.node
        self.policy_status, self.task_status = {}, {}
        self.policy_stamp = 0.0  # receive time of the last policy status
        n.create_subscription(DiagnosticStatus, f'{ns}/{topics.POLICY_STATUS}', self._on_policy, qos.LATCHED)
        n.create_subscription(DiagnosticStatus, f'{ns}/{topics.TASK_STATUS}', self._on_task, qos.LATCHED)
        self.point = n.create_publisher(PointStamped, f'{ns}/{topics.REFERRING_POINT}', qos.COMMANDS)
        self.reset_services = {'sim': topics.SIM_RESET, 'policy': topics.POLICY_RESET}

    def _on_policy(self, msg) -> None:
        self.policy_status, self.policy_stamp = status_values(msg), time.monotonic()

    def _on_task(self, msg) -> None:
        self.task_status = status_values(msg)

    def state(self) -> str:
        return str(self.policy_status.get('state', ''))

    def reset(self, which: str, timeout_s: float = 20.0) -> str:
        """Call /sim/reset ('sim') or /rev/reset ('policy'); the reply's message ('' on time-out)."""
        return self.call_trigger(f'{self.ns}/{self.reset_services[which]}', timeout_s)

    def start_episode(self, point) -> bool:
        """Reset the sim, then the policy, then publish `point` (3,); True when the policy runs."""
        self.task_status = {}
        self.reset('sim')
        self.spin_for(0.5)
        self.reset('policy')
        self.point.publish(make_point_stamped(point, topics.BASE_FRAME, self.node.get_clock().now().to_msg()))
        return self.wait_for(lambda: self.state() == 'running', 30.0)

    def success(self) -> bool:
        value = self.task_status.get('success_so_far', self.task_status.get('success', 'False'))
        return str(value).lower() == 'true'

    def moving(self) -> bool:
        return bool(self.rec.states) and float(np.max(np.abs(self.rec.states[-1][2]))) > MOVING_RAD_S


def launch_stack(ns: str, log_dir, checkpoint, task: str, seed: int, nodes=STACK) -> dict:
    """Start `nodes` of the full stack in `ns` (the sim at its real camera, with its clock)."""
    params = {'sim_bridge_node': (f'task:={task}', f'seed:={seed}', 'publish_clock:=true'),
              'ik_node': (),
              'policy_node': (f'checkpoint:={checkpoint}', 'auto_start:=false'),
              'recorder_node': (f'out_dir:={log_dir}/bags{ns.replace("/", "_")}', 'auto_start:=true')}
    return {n: launch(n, ns, log_dir, params[n], lean=False) for n in nodes}


def stack_ready(driver) -> bool:
    return driver.state() in ('ready', 'done') and bool(driver.task_status) and len(driver.rec.states) > 10


def kill_mid_episode(victim: str, log_dir, checkpoint, point, task: str = 'pick_place', seed: int = 1000,
                     run_s: float = 2.5, after_s: float = 1.5, tries: int = 1) -> dict:
    """Run an episode through the stack, SIGKILL `victim` `run_s` s into it, restart it after
    `after_s`, then start a fresh episode with /sim/reset + /rev/reset and the same point; up
    to `tries` such episodes while they fail (the policy's own failures, not the restart's).

    Returns:
        {'victim', 'moving_at_kill', 'rest_s' (simulated s from the kill until the arm is at rest;
        None for sim_bridge_node, whose arm died with it, and for recorder_node, whose loss must
        not stop the arm), 'episode_continued' (recorder_node: the policy's episode went on,
        running, holding or done), 'state_after_kill',
        'episode_after_restart': {'done', 'success', 'wall_s'} (the last one tried),
        'episodes_after_restart': all of those, in order, 'commands': command_violations
        (the worst ik_node process), 'exit_codes', 'problems' (processes not killed)}.
    """
    ns = fresh_namespace(f'ep_kill_{victim}')
    procs = launch_stack(ns, log_dir, checkpoint, task, seed)
    driver = EpisodeDriver(ns)
    result = {'victim': victim}
    try:
        if not driver.wait_for(lambda: stack_ready(driver), 2 * STARTUP_S, list(procs.values())):
            raise RuntimeError(f'stack did not start: {[p.output()[-400:] for p in procs.values()]}')
        result['episode_started'] = driver.start_episode(point)
        driver.spin_for(run_s)
        result['driver_lag_s'] = driver.catch_up(2.0)
        # kill while the arm moves: a hold (stale joint states at start-up under load, a grasp's
        # wait) can leave it still at run_s
        driver.wait_for(driver.moving, 5.0, list(procs.values()))
        result['moving_at_kill'] = driver.moving()
        t_kill, t_kill_wall = time.monotonic(), time.time()
        procs[victim].kill()
        if victim in ('policy_node', 'ik_node'):
            _spin_until_rest(driver, t_kill, after_s)
            result['last_speed_rad_s'] = _last_speed(driver)
            result['rest_s'] = _rest_time(driver.rec.states, driver.rec.state_stamps, t_kill)
            result['command_rest_s'] = _command_rest_time(driver.rec.commands, driver.rec.command_stamps, t_kill_wall)
        else:
            driver.spin_for(after_s)
        if victim == 'recorder_node':  # holding for a while (a starved stream) is still the same episode
            result['state_after_kill'] = driver.state()
            result['episode_continued'] = (driver.policy_stamp > t_kill
                                           and driver.state() not in ('ready', 'waiting_for_inputs', ''))
        t_restart, t_restart_wall = time.monotonic(), time.time()
        procs[victim] = launch_stack(ns, log_dir, checkpoint, task, seed, (victim,))[victim]
        driver.wait_for(lambda: stack_ready(driver) and driver.policy_stamp > t_restart
                        and any(t > t_restart for t, *_ in driver.rec.states)
                        and _commanding_since(driver, t_restart_wall), 2 * STARTUP_S, list(procs.values()))
        episodes = result['episodes_after_restart'] = []
        while len(episodes) < max(tries, 1) and not (episodes and episodes[-1]['success']):
            episodes.append(_episode(driver, point, procs))
        result['episode_after_restart'] = episodes[-1]
        result['commands'] = _worst_stream(driver.rec, t_kill_wall if victim == 'ik_node' else None)
    finally:
        stopped = shut_down(list(procs.values()), driver)
    return {**result, **stopped}


def _episode(driver, point, procs) -> dict:
    """/sim/reset + /rev/reset + `point`, until the policy is done: {'done', 'success', 'wall_s'}."""
    start = time.monotonic()
    started = driver.start_episode(point)
    done = started and driver.wait_for(lambda: driver.state() == 'done', EPISODE_TIMEOUT_S, list(procs.values()))
    driver.spin_for(1.5)  # the arm settles, the last task status arrives
    return {'done': bool(done), 'success': driver.success(), 'wall_s': round(time.monotonic() - start, 1)}


def _spin_until_rest(driver, t_kill: float, min_s: float, max_s: float = SETTLE_MAX_S) -> None:
    """Spin at least `min_s` s after the kill, then until the arm has been at rest for
    REST_HOLD_S of simulated time (a slow simulator on a loaded machine gets its time) or
    `max_s` s of wall time have passed since t_kill."""
    def settled() -> bool:
        rest = _rest_time(driver.rec.states, driver.rec.state_stamps, t_kill)
        return rest is not None and driver.rec.state_stamps[-1] - _kill_stamp(driver, t_kill) - rest >= REST_HOLD_S
    driver.spin_for(min_s)
    driver.wait_for(settled, max(max_s - (time.monotonic() - t_kill), 0.0))


def _kill_stamp(driver, t_kill: float) -> float:
    """Simulated stamp of the last state received before t_kill, s."""
    before = [stamp for (t, *_), stamp in zip(driver.rec.states, driver.rec.state_stamps) if t <= t_kill]
    return before[-1] if before else driver.rec.state_stamps[0]


def _last_speed(driver) -> float:
    """Largest |qd| of the last joint state, rad/s (NaN without states)."""
    return float(np.max(np.abs(driver.rec.states[-1][2]))) if driver.rec.states else float('nan')


def _commanding_since(driver, t_wall: float) -> bool:
    """ik_node has published a command stamped after system time t_wall (s): a restarted
    ik_node is up, so the next episode starts with it, not before it."""
    stamps = driver.rec.command_stamps
    return bool(stamps) and stamps[-1] > t_wall


def _worst_stream(rec, t_kill_wall=None) -> dict:
    """worst_violations of the recorded command stream; with t_kill_wall (system time of the
    kill, s) split into the two ik_node processes by the commands' stamps: the killed one stamped
    nothing after it, the restarted one nothing before it (where the driver was when the kill
    happened is no boundary: it may still have had the dead process's last commands queued)."""
    q = [c for _t, c in rec.commands]
    if t_kill_wall is None:
        return worst_violations([q])
    after = np.flatnonzero(np.asarray(rec.command_stamps, float) > t_kill_wall)
    split = int(after[0]) if len(after) else len(q)
    return worst_violations([q[:split], q[split:]])


def policy_signal_rounds(rounds: int, log_dir, checkpoint, point, task: str = 'pick_place', seed: int = 1000,
                         work_s: float = 0.5) -> dict:
    """policy_node stopped mid-episode: the sim and ik_node keep running, each round starts a
    fresh policy_node, starts an episode with `point`, lets it plan and stream for `work_s` and
    sends SIGINT / SIGTERM (alternating).

    Returns:
        {'rounds', 'clean' (exit 0, no problem line, the episode ran before the signal),
         'failures': [{'round', 'signal', 'exit_code', 'running', 'problems', 'log'}]}.
    """
    ns = fresh_namespace('policy_sig')
    arm = launch_stack(ns, log_dir, checkpoint, task, seed, ('sim_bridge_node', 'ik_node'))
    driver = EpisodeDriver(ns)
    clean, failures = 0, []
    try:
        for k in range(rounds):
            sig = (signal.SIGINT, signal.SIGTERM)[k % 2]
            t_start = time.monotonic()
            proc = launch_stack(ns, log_dir, checkpoint, task, seed, ('policy_node',))['policy_node']
            up = driver.wait_for(lambda: driver.policy_stamp > t_start and driver.state() == 'ready',
                                 2 * STARTUP_S, [proc, *arm.values()])
            running = up and _start_without_reset(driver, point)
            driver.spin_for(work_s)
            code = proc.stop(sig)
            problems = proc.problems()
            if running and code == 0 and not problems:
                clean += 1
            else:
                failures.append({'round': k, 'signal': sig.name, 'exit_code': code, 'running': running,
                                 'problems': problems[:5], 'log': str(proc.log_path)})
            if any(not p.alive() for p in arm.values()):
                failures.append({'round': k, 'arm_nodes_exited': [n for n, p in arm.items() if not p.alive()]})
                break
    finally:
        stopped = shut_down(list(arm.values()), driver)
    return {'rounds': rounds, 'clean': clean, 'failures': failures, 'arm_nodes': stopped}


def _start_without_reset(driver, point) -> bool:
    """A fresh policy_node waits in 'ready' for a point: publish it, True once it runs."""
    driver.point.publish(make_point_stamped(point, topics.BASE_FRAME, driver.node.get_clock().now().to_msg()))
    return driver.wait_for(lambda: driver.state() == 'running', 30.0)
