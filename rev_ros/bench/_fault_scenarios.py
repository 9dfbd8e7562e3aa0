"""Fault scenarios over real DDS: hostile-message fuzzing, signal stops, kill -9 and recovery.

Each scenario starts its nodes (see `_fault_rig`), returns a dict of counts and stops every
process it started, whatever happens. Sizes are arguments: the tests run short versions,
`rev bench faults` the long ones.
"""
import signal
import time

import numpy as np

from rev_msgs_py import topics
from rev_ros.arm import robot
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.bench import _fault_messages as fm
from rev_ros.bench._fault_rig import (Driver, command_violations, fresh_namespace, launch, stop_all,
                                      worst_violations)

STARTUP_S = 60.0  # generous: the machine is shared
RECOVERED_M = 0.02  # tcp back on the circle within this, m
RECOVERY_GRACE_S = 6.0  # after the tracking window, how long recovery may still take on a loaded machine
RATE_HZ = 200.0


def _home_quaternion():
    return PiperKinematics().fk(robot.HOME_Q).quaternion_xyzw


def shut_down(procs, driver, sig=signal.SIGINT) -> dict:
    """Stop the driver and the processes; exit codes and problem lines per node."""
    try:
        if driver is not None:
            driver.close()
    finally:
        codes = stop_all(procs, sig)
    return {'exit_codes': codes, 'problems': {p.name: p.problems() for p in procs},
            'logs': {p.name: str(p.log_path) for p in procs}}


def _publish_mixed(driver, rng, streams, n_per_topic: int, seconds: float, burst: int = 1) -> dict:
    """Publish n_per_topic messages on each stream over about `seconds`.

    Args:
        streams: {topic label: (publisher, make(rng, t) -> (kind, msg))}.
        burst: messages per stream published back to back on each tick (a burst at wire speed).

    Returns:
        {label: {kind: count}}.
    """
    counts = {label: {} for label in streams}
    sent = 0
    ticks = int(np.ceil(n_per_topic / burst))
    period = seconds / ticks
    start = time.monotonic()
    for k in range(ticks):
        t = time.monotonic() - start
        for label, (pub, make) in streams.items():
            for _ in range(min(burst, n_per_topic - k * burst)):
                kind, msg = make(rng, t)
                if hasattr(msg, 'header'):
                    msg.header.stamp = driver.node.get_clock().now().to_msg()
                pub.publish(msg)
                counts[label][kind] = counts[label].get(kind, 0) + 1
                sent += 1
        driver.spin_for(max(0.0, start + (k + 1) * period - time.monotonic()))
    return counts


def fuzz_ik_node(n_per_topic: int, seed: int, log_dir, seconds: float = 12.0) -> dict:
    """ik_node against a loopback arm while its three subscriptions get mixed hostile messages.

    Returns:
        {'sent': per-topic kinds, 'alive', 'commands': command_violations(...),
         'stale_status_words': the ik_status message after the stream stopped, 'exit_codes', 'problems'}.
    """
    ns = fresh_namespace('fuzz_ik')
    proc = launch('ik_node', ns, log_dir)
    driver = Driver(ns, loopback=True)
    try:
        started = driver.wait_for(lambda: len(driver.rec.commands) > 10, STARTUP_S, [proc],
                                  poke=driver.publish_state)
        rng = np.random.default_rng(seed)
        quat = _home_quaternion()
        streams = {
            'rev/target_pose': (driver.targets, lambda r, t: fm.target_pose(r, t, quat)),
            'rev/gripper_cmd': (driver.gripper, lambda r, t: fm.gripper_cmd(r)),
            'joint_states': (driver.states, lambda r, t: fm.joint_state(r, driver.q, driver.gripper_m)),
        }
        sent = _publish_mixed(driver, rng, streams, n_per_topic, seconds, burst=4) if started else {}
        stop_time = time.monotonic()
        driver.spin_for(1.5)  # the stream stopped: brake and hold
        alive = proc.alive()
        words = [m for t, code, m in driver.rec.statuses if t > stop_time and 'stale' in m]
        result = {'sent': sent, 'started': started, 'alive': alive,
                  'commands': command_violations([c for _, c in driver.rec.commands], RATE_HZ),
                  'stale_status_words': words[-1] if words else ''}
    finally:
        stopped = shut_down([proc], driver)
    return {**result, **stopped}


def fuzz_policy_node(n_per_topic: int, seed: int, log_dir, seconds: float = 12.0) -> dict:
    """policy_node in the full stack (sim bridge, ik_node) while its subscriptions get mixed
    hostile messages: referring points and paths, camera images and joint states.

    Returns:
        {'sent', 'started', 'alive', 'commands': command_violations(...) of joint_ctrl_single,
         'targets': count, 'bad_targets': non-finite or outside the policy's workspace box,
         'states_seen': policy states reported, 'exit_codes', 'problems'}.
    """
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PointStamped, PoseStamped
    from nav_msgs.msg import Path
    from sensor_msgs.msg import Image

    from rev_msgs_py import qos
    from rev_ros.bench._fault_rig import RECORD_ALL
    from rev_ros.nodes.policy_config import PolicyNodeConfig
    ns = fresh_namespace('fuzz_policy')
    procs = [launch('sim_bridge_node', ns, log_dir, ('camera_hz:=30.0', 'camera_width:=128', 'camera_height:=128',
                                                     'seed:=1000')),
             launch('ik_node', ns, log_dir), launch('policy_node', ns, log_dir)]
    driver = Driver(ns)
    states, targets = [], []
    n = driver.node
    n.create_subscription(DiagnosticStatus, f'{ns}/{topics.POLICY_STATUS}',
                          lambda m: states.append({kv.key: kv.value for kv in m.values}.get('state')), RECORD_ALL)
    n.create_subscription(PoseStamped, f'{ns}/{topics.TARGET_POSE}',
                          lambda m: targets.append([m.pose.position.x, m.pose.position.y, m.pose.position.z]),
                          RECORD_ALL)
    point_pub = n.create_publisher(PointStamped, f'{ns}/{topics.REFERRING_POINT}', qos.COMMANDS)
    path_pub = n.create_publisher(Path, f'{ns}/referring_path', qos.COMMANDS)
    image_pub = n.create_publisher(Image, f'{ns}/{topics.COLOR_IMAGE}', qos.SENSOR_DATA)
    valid = np.array([0.25, 0.05, 0.2])
    try:
        started = driver.wait_for(lambda: 'ready' in states and driver.rec.states, 180.0, procs)
        rng = np.random.default_rng(seed)

        def real_q():
            return driver.rec.states[-1][1] if driver.rec.states else robot.HOME_Q

        streams = {
            'referring_point': (point_pub, lambda r, t: fm.referring_point(r, valid)),
            'referring_path': (path_pub, lambda r, t: fm.referring_path(r, valid)),
            'camera/color/image_raw': (image_pub, lambda r, t: fm.color_image(r, size=128)),
            'joint_states': (driver.states, lambda r, t: fm.joint_state(r, real_q(), 0.08)),
        }
        sent = _publish_mixed(driver, rng, streams, n_per_topic, seconds, burst=4) if started else {}
        driver.spin_for(2.0)
        alive = all(p.alive() for p in procs)
        cfg = PolicyNodeConfig()
        lo, hi = np.asarray(cfg.workspace_min), np.asarray(cfg.workspace_max)
        xyz = np.asarray(targets, float).reshape(-1, 3)
        bad = ~np.all(np.isfinite(xyz), axis=1) | np.any((xyz < lo - 0.05) | (xyz > hi + 0.05), axis=1)
        result = {'sent': sent, 'started': bool(started), 'alive': alive,
                  'commands': command_violations([c for _, c in driver.rec.commands], RATE_HZ),
                  'targets': len(xyz), 'bad_targets': int(np.sum(bad)),
                  'bad_target_examples': xyz[bad][:5].round(3).tolist(), 'states_seen': sorted(set(states) - {None})}
    finally:
        stopped = shut_down(procs, driver)
    return {**result, **stopped}


def fuzz_sim_bridge(n_per_topic: int, seed: int, log_dir, seconds: float = 10.0) -> dict:
    """sim_bridge_node with mixed hostile joint_ctrl_single commands; its joint_states are checked.

    Returns:
        {'sent', 'alive', 'states': number of joint states seen, 'bad_states': non-finite or
         beyond the joint limits (+0.05 rad) / opening (+5 mm), 'exit_codes', 'problems'}.
    """
    ns = fresh_namespace('fuzz_sim')
    proc = launch('sim_bridge_node', ns, log_dir)
    driver = Driver(ns)
    try:
        started = driver.wait_for(lambda: len(driver.rec.states) > 10, STARTUP_S, [proc])
        rng = np.random.default_rng(seed)
        streams = {'joint_ctrl_single': (driver.commands, lambda r, t: fm.joint_command(r, robot.HOME_Q))}
        sent = _publish_mixed(driver, rng, streams, n_per_topic, seconds, burst=4) if started else {}
        driver.spin_for(0.5)
        q = np.array([s[1] for s in driver.rec.states]).reshape(-1, 6)
        g = np.array([s[3] for s in driver.rec.states])
        bad = (~np.all(np.isfinite(q), axis=1) | np.any(q < robot.ARM_LOWER - 0.05, axis=1)
               | np.any(q > robot.ARM_UPPER + 0.05, axis=1) | ~np.isfinite(g) | (g < -0.005) | (g > 0.085))
        result = {'sent': sent, 'started': started, 'alive': proc.alive(), 'states': int(len(q)),
                  'bad_states': int(np.sum(bad))}
    finally:
        stopped = shut_down([proc], driver)
    return {**result, **stopped}


def fuzz_recorder(n_per_topic: int, seed: int, log_dir, seconds: float = 10.0) -> dict:
    """recorder_node recording mixed hostile joint states, commands and images; the bag is read back.

    Returns:
        {'sent', 'alive', 'bag_readable', 'skipped' (malformed messages the reader left out),
         'joint_states_read', 'exit_codes', 'problems'}.
    """
    from pathlib import Path

    from rev_ros.bags import find_bags, read_episode
    from rev_ros.bags.errors import BagError
    from rev_ros.bags.read import KEY_SKIPPED
    ns = fresh_namespace('fuzz_rec')
    out_dir = Path(log_dir) / ns.strip('/')
    proc = launch('recorder_node', ns, log_dir, (f'out_dir:={out_dir}', 'auto_start:=true',
                                                 'flush_period_s:=0.2'))
    driver = Driver(ns)
    try:
        pubs = (driver.states, driver.commands, driver.images)
        started = driver.wait_for(lambda: min(p.get_subscription_count() for p in pubs) > 0,
                                  STARTUP_S, [proc])
        rng = np.random.default_rng(seed)
        streams = {'joint_states': (driver.states, lambda r, t: fm.joint_state(r, robot.HOME_Q)),
                   'joint_ctrl_single': (driver.commands, lambda r, t: fm.joint_command(r, robot.HOME_Q)),
                   'camera/color/image_raw': (driver.images, lambda r, t: fm.color_image(r))}
        sent = _publish_mixed(driver, rng, streams, n_per_topic, seconds, burst=4) if started else {}
        driver.spin_for(0.5)
        result = {'sent': sent, 'started': started, 'alive': proc.alive()}
    finally:
        stopped = shut_down([proc], driver)
    result.update(stopped)
    try:
        log = read_episode(find_bags(out_dir)[0])
        result.update(bag_readable=True, skipped=log.metadata.get(KEY_SKIPPED, {}),
                      joint_states_read=int(len(log.joint_times)))
    except (BagError, IndexError, FileNotFoundError) as err:
        result.update(bag_readable=False, bag_error=str(err))
    return result


# ---- signals ------------------------------------------------------------------------------------
SYSTEM = ('sim_bridge_node', 'ik_node', 'recorder_node')


def signal_round(sig, log_dir, nodes=SYSTEM, work_s: float = 1.0) -> dict:
    """Start `nodes` together in one namespace (the sim drives ik_node, the recorder records),
    stream circle targets until every node works, then send `sig` to all at once mid-work.

    Returns:
        {'working': True when all nodes worked before the signal, 'exit_codes', 'problems'}.
    """
    ns = fresh_namespace('sig')
    params = {'recorder_node': (f'out_dir:={log_dir}/bags{ns.replace("/", "_")}', 'auto_start:=true')}
    procs = [launch(n, ns, log_dir, params.get(n, ())) for n in nodes]
    driver = Driver(ns)
    quat = _home_quaternion()

    def send(t):
        driver.targets.publish(fm._pose(fm.circle_point(t), quat))
    try:
        def working():
            ok = True
            if 'ik_node' in nodes:
                ok &= len(driver.rec.commands) > 20
            if 'sim_bridge_node' in nodes:
                ok &= len(driver.rec.states) > 20
            if 'recorder_node' in nodes:
                ok &= driver.states.get_subscription_count() >= 1 + ('ik_node' in nodes)
            return ok
        working_ok = driver.wait_for(working, STARTUP_S, procs, poke=lambda: send(0.0))
        driver.spin_for(work_s, every=send)
        return {'working': bool(working_ok and all(p.alive() for p in procs)),
                **shut_down(procs, None, sig)}
    finally:
        driver.close()
        for p in procs:
            if p.alive():
                p.kill()


def signal_rounds(rounds: int, log_dir, nodes=SYSTEM, work_s: float = 1.0,
                  signals=(signal.SIGINT, signal.SIGTERM)) -> dict:
    """`rounds` signal rounds, cycling through `signals` (default: alternating SIGINT and SIGTERM).

    Returns:
        {'rounds', 'clean': {node: clean stops (exit 0, no traceback, worked before)},
         'failures': [round details of unclean stops]}.
    """
    clean = {n: 0 for n in nodes}
    failures = []
    for k in range(rounds):
        sig = signals[k % len(signals)]
        r = signal_round(sig, log_dir, nodes, work_s)
        for n in nodes:
            if r['working'] and r['exit_codes'][n] == 0 and not r['problems'][n]:
                clean[n] += 1
            else:
                failures.append({'round': k, 'signal': sig.name, 'node': n, 'working': r['working'],
                                 'exit_code': r['exit_codes'][n], 'problems': r['problems'][n][:5],
                                 'log': r['logs'][n]})
    return {'rounds': rounds, 'clean': clean, 'failures': failures}


# ---- kill -9 ------------------------------------------------------------------------------------
VICTIMS = ('target_source', 'target_process', 'ik_node', 'sim_bridge_node')
# target_process: ik_node's stale timeout is raised to this, so only the liveliness watch can stop it in time
LIVELINESS_PROOF_TIMEOUT_S = 1.0
DISCONTINUITIES = VICTIMS + ('sim_reset',)  # sim_reset: /sim/reset teleports the arm while ik_node holds
REST_SPEED_RAD_S = 0.02
REST_BAND_RAD = 0.005  # at rest: every joint within this of where it stopped (0.29 deg)
# ... for at least this long (s of simulated time) to the end of the record (5 mrad in 0.3 s: 0.017 rad/s)
REST_WINDOW_S = 0.3
SIM_CLOCK = ('publish_clock:=true',)  # joint states stamped in simulated time: rest is timed by the physics


def standstill_start(q, window_rad: float = REST_BAND_RAD) -> int:
    """Index of the first sample from which every joint stays within `window_rad` of where it
    was then, to the end of the record (the position window of a safe operating stop).

    Args:
        q: (N, 6) measured joint positions, rad, N >= 1.
        window_rad: the standstill window, rad.
    """
    q = np.asarray(q, float).reshape(-1, 6)
    high = np.maximum.accumulate(q[::-1], axis=0)[::-1]
    low = np.minimum.accumulate(q[::-1], axis=0)[::-1]
    inside = np.all((high - q < window_rad) & (q - low < window_rad), axis=1)
    outside = np.flatnonzero(~inside)
    return int(outside[-1] + 1) if len(outside) else 0


def _clock_epoch(stamps, received, t_kill: float) -> tuple:
    """(first, last + 1) indices of the samples on the simulated clock running at t_kill: the
    sim's clock starts again at every /sim/reset, so the stamps go back there."""
    starts = np.flatnonzero(np.diff(stamps) < 0) + 1
    first = max((int(j) for j in starts if received[j] <= t_kill), default=0)
    return first, min((int(j) for j in starts if j > first), default=len(stamps))


def _rest_time(states, stamps, t_kill: float):
    """Simulated seconds from t_kill until the arm is at rest for good: every joint stays within
    REST_BAND_RAD of where it was then, for at least REST_WINDOW_S to the end of the record;
    None when it is not.

    Rest is a position window (as a safe operating stop monitors it), not a speed: with the
    fingers holding a cube the velocities the simulator reports chatter (joint4 up to 0.06 rad/s
    in a failed CI run), and the wrist can slip a few mrad slowly after the kill while ik_node's
    command is already at rest.

    Args:
        states: driver.rec.states, (receive time s, q, qd, gripper) each.
        stamps: their header stamps, s of simulated time (the sim publishes its clock), so a
            simulator starved of the CPU for a while on a loaded machine does not count as motion.
        t_kill: receive-clock time of the kill, s.
    """
    if not states:
        return None
    received = np.array([t for t, *_ in states], float)
    st = np.asarray(stamps, float)
    first, last = _clock_epoch(st, received, t_kill)
    received, st = received[first:last], st[first:last]
    q = np.array([q for _t, q, _qd, _g in states[first:last]], float).reshape(-1, 6)
    before = np.flatnonzero(received <= t_kill)
    if not len(before) or before[-1] == len(st) - 1:
        return None
    k0 = int(before[-1])
    start = k0 + standstill_start(q[k0:])
    if st[-1] - st[start] < REST_WINDOW_S:
        return None
    return float(max(st[start] - st[k0], 0.0))


def _command_rest_time(commands, stamps, t_kill_wall: float, rate_hz: float = RATE_HZ):
    """System-clock seconds from t_kill_wall until ik_node's command is at rest for good (the
    finite-difference speed of every joint below REST_SPEED_RAD_S), from the commands' own
    stamps; None without commands after the kill. Tells a slow ik_node from a slow arm.

    Args:
        commands: driver.rec.commands, (receive time s, (7,) positions) each.
        stamps: their header stamps, s (ik_node's system clock).
        t_kill_wall: time.time() of the kill, s.
    """
    q = np.asarray([c[:6] for _t, c in commands], float).reshape(-1, 6)
    st = np.asarray(stamps, float)
    if len(q) < 2 or not np.any(st > t_kill_wall):
        return None
    speed = np.max(np.abs(np.diff(q, axis=0)), axis=1) * rate_hz
    moving = np.flatnonzero((speed >= REST_SPEED_RAD_S) & (st[1:] > t_kill_wall))
    return float(st[moving[-1] + 1] - t_kill_wall) if len(moving) else 0.0


def kill_and_recover(victim: str, log_dir, track_s: float = 3.0, after_s: float = 1.5) -> dict:
    """sim_bridge_node + ik_node tracking a circle; SIGKILL `victim` mid-motion, then restart it.

    victim 'target_source' stops the target stream dead (this process stops publishing: a
    frozen policy_node, seen only by ik_node's stale-target timeout); 'target_process' SIGKILLs
    a separate target streamer that offers policy_node's DDS liveliness lease (a killed
    policy_node), with ik_node's stale timeout raised to LIVELINESS_PROOF_TIMEOUT_S so that only
    its liveliness watch can stop the arm in time, while this process goes on publishing the
    circle until the restart (the remains of the killed node, which ik_node must ignore);
    'ik_node' and 'sim_bridge_node' are SIGKILLed processes. Killed processes are restarted
    after `after_s`.

    Returns:
        {'rest_s': simulated s from the kill until the arm is at rest (None for the sim itself),
         'commands': command_violations of each ik_node process's stream (worst of the two),
         'restart_jump_rad': first command of a restarted ik_node minus the measured joints,
         'recovered': the arm tracks the circle again (tcp within 2 cm), 'tracking_error_m',
         'driver_lag_s': how far the recorder lagged the nodes at the kill,
         'command_rest_s': system-clock s until ik_node's command was at rest (see _command_rest_time),
         'exit_codes', 'problems' (of the processes that were not killed)}.
    """
    ns = fresh_namespace(f'kill_{victim}')
    t0, t0_wall = time.monotonic(), time.time()
    params = {'sim_bridge_node': SIM_CLOCK, 'target_streamer': (f't0:={t0_wall!r}',),
              'ik_node': (f'target_timeout_s:={LIVELINESS_PROOF_TIMEOUT_S}',) if victim == 'target_process' else ()}

    def start(name):
        return launch(name, ns, log_dir, params[name])
    procs = {n: start(n) for n in ('sim_bridge_node', 'ik_node')}
    if victim == 'target_process':
        procs['target_streamer'] = start('target_streamer')
    driver = Driver(ns)
    quat = _home_quaternion()
    kin = PiperKinematics()

    remains = [False]  # target_process: from its kill to its restart, this process goes on

    def send(_t):  # publishing the circle, as a stream process outliving a killed policy_node would
        if victim != 'target_process' or remains[0]:  # else the streamer process publishes the circle
            driver.targets.publish(fm._pose(fm.circle_point(time.monotonic() - t0), quat))
    result = {'victim': victim}
    try:
        ok = driver.wait_for(lambda: len(driver.rec.commands) > 20 and len(driver.rec.states) > 20,
                             STARTUP_S, list(procs.values()))
        if not ok:
            raise RuntimeError(f'nodes did not start: {[p.output()[-500:] for p in procs.values()]}')
        driver.spin_for(track_s, every=send)
        if victim == 'sim_reset':
            driver.spin_for(0.8)  # the stream stopped: brake and hold, then teleport the arm home
        # the kill's place in the record: what the nodes published until now must be taken first
        result['driver_lag_s'] = driver.catch_up(2.0, every=None if victim == 'sim_reset' else send)
        t_kill, t_kill_wall = time.monotonic(), time.time()
        if victim in procs or victim == 'target_process':
            procs['target_streamer' if victim == 'target_process' else victim].kill()
            remains[0] = victim == 'target_process'
            driver.spin_for(after_s, every=send)
        elif victim == 'sim_reset':
            result['reset_reply'] = driver.call_trigger(f'{driver.ns}/{topics.SIM_RESET}')
            driver.spin_for(after_s)
            result['resync_status'] = next((m for t, code, m in driver.rec.statuses
                                            if t > t_kill and code == 'resyncing'), '')
        else:
            driver.spin_for(after_s)
        result['rest_s'] = (None if victim in ('sim_bridge_node', 'sim_reset')
                            else _rest_time(driver.rec.states, driver.rec.state_stamps, t_kill))
        result['command_rest_s'] = _command_rest_time(driver.rec.commands, driver.rec.command_stamps, t_kill_wall)
        after = [(code, m) for t, code, m in driver.rec.statuses if t > t_kill]
        result['statuses_after_kill'] = list(dict.fromkeys(after))[:6]
        result['stop_reason'] = next((m for code, m in after if code in ('stale_target_stopping', 'holding')), '')
        t_restart = time.monotonic()
        if victim == 'target_process':
            remains[0] = False
            procs['target_streamer'] = start('target_streamer')
        elif victim in procs:
            procs[victim] = start(victim)
        driver.wait_for(lambda: any(t > t_restart for t, _c in driver.rec.commands)
                        and any(t > t_restart for t, *_ in driver.rec.states), STARTUP_S,
                        poke=lambda: send(0.0))
        driver.spin_for(track_s, every=send)
        deadline = time.monotonic() + RECOVERY_GRACE_S  # a loaded machine lags: keep tracking a while
        while _tracking_error(driver, kin, time.monotonic() - t0) >= RECOVERED_M and time.monotonic() < deadline:
            driver.spin_for(0.2, every=send)
        result.update(_recovery(driver, kin, victim, t_kill, t_restart, time.monotonic() - t0))
    finally:
        stopped = shut_down(list(procs.values()), driver)
    return {**result, **stopped}


def _recovery(driver, kin, victim, t_kill, t_restart, t_now) -> dict:
    cmds = driver.rec.commands
    if victim == 'ik_node':  # two processes: check each stream on its own
        segments = [[c for t, c in cmds if t <= t_kill], [c for t, c in cmds if t > t_restart]]
    else:
        segments = [[c for _t, c in cmds]]
    out = {'commands': worst_violations(segments)}
    if victim == 'ik_node':
        first = segments[1][0][:6]
        measured = [q for t, q, _qd, _g in driver.rec.states if t <= t_restart][-1]
        out['restart_jump_rad'] = float(np.max(np.abs(first - measured)))
    error = _tracking_error(driver, kin, t_now)
    out.update(tracking_error_m=error, recovered=error < RECOVERED_M)
    return out


def _tracking_error(driver, kin, t_s: float) -> float:
    """Distance of the measured tcp from the circle target at time t_s since the start, m."""
    if not driver.rec.states:
        return float('inf')
    return float(np.linalg.norm(kin.fk(driver.rec.states[-1][1]).position - fm.circle_point(t_s)))
