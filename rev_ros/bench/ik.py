"""IK solve time, Ruckig / servo cycle time and (with --ros) ik_node's command-stream jitter.

Figures (all in ms): IK wall time (and CPU time of this thread, which leaves out preemption on a
shared machine) per new target warm-started from the previous solution while the
targets follow a random smooth joint-space walk (30 Hz stream: about 1 cm per target); one
`JointTrajectoryGenerator.update()` and one `ArmServo.update()`; and with --ros, the inter-arrival
times of `joint_ctrl_single` at a subscriber in this process while `ik_node` runs as a subprocess
(deviation from the period, p99).
"""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from rev_ros.arm import robot
from rev_ros.arm.ik_solver import IkConfig, IkSolver
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.arm.motion import JointTrajectoryGenerator, load_motion_limits
from rev_ros.arm.servo import ArmServo, ServoConfig

WALK_STEP_RAD = 0.01  # joint-space step between consecutive targets (about 1 cm at the tcp)
EDGE_RAD = 0.1  # the walk stays this far inside the joint limits


def add_arguments(parser) -> None:
    """Options of `rev bench ik`."""
    parser.add_argument('--targets', type=int, default=2000, help='IK solves timed')
    parser.add_argument('--cycles', type=int, default=4000, help='generator / servo cycles timed')
    parser.add_argument('--ros', action='store_true', help='also measure ik_node jitter over DDS')
    parser.add_argument('--ros-seconds', type=float, default=10.0, help='length of the jitter run')
    parser.add_argument('--rate-hz', type=float, default=200.0, help='ik_node command rate')
    parser.add_argument('--seed', type=int, default=0, help='random seed')
    parser.add_argument('--ik-param', action='append', default=[], metavar='NAME:=VALUE',
                        help='extra ik_node parameter for --ros (repeatable), e.g. spin_margin_s:=0.0005')


def _summary_ms(seconds) -> dict:
    ms = 1000.0 * np.asarray(seconds)
    return {'median_ms': float(np.median(ms)), 'p99_ms': float(np.percentile(ms, 99)),
            'max_ms': float(np.max(ms)), 'n': int(ms.size)}


def _joint_walk(kin, n: int, rng) -> np.ndarray:
    """(n, 6) smooth random joint walk inside the limits, rad."""
    lower, upper = kin.lower + EDGE_RAD, kin.upper - EDGE_RAD
    q, direction = robot.HOME_Q.copy(), rng.normal(size=6)
    walk = []
    for _ in range(n):
        direction = 0.9 * direction + 0.1 * rng.normal(size=6)
        step = WALK_STEP_RAD * direction / np.linalg.norm(direction)
        q = np.clip(q + step, lower, upper)
        direction[(q <= lower) | (q >= upper)] *= -1.0
        walk.append(q.copy())
    return np.array(walk)


def bench_ik(n: int, seed: int) -> dict:
    """IK time per new target from the previous solution (warm start)."""
    kin = PiperKinematics()
    solver = IkSolver(kin, IkConfig())
    poses = [kin.fk(q) for q in _joint_walk(kin, n, np.random.default_rng(seed))]
    q, times, cpu_times, iterations, converged = robot.HOME_Q.copy(), [], [], [], 0
    for pose in poses:
        c0, t0 = time.thread_time(), time.perf_counter()
        result = solver.solve(pose.position, pose.quaternion_xyzw, q)
        times.append(time.perf_counter() - t0)
        cpu_times.append(time.thread_time() - c0)
        iterations.append(result.iterations)
        converged += result.converged
        q = result.q
    figures = _summary_ms(times)
    figures.update(cpu_median_ms=1000 * float(np.median(cpu_times)),
                   cpu_p99_ms=1000 * float(np.percentile(cpu_times, 99)),
                   iterations_median=float(np.median(iterations)),
                   iterations_p99=float(np.percentile(iterations, 99)),
                   converged_fraction=converged / n)
    return figures


def bench_cycles(n: int, seed: int, rate_hz: float) -> dict:
    """Time of one generator update and one full servo update (targets every ~30 Hz)."""
    kin = PiperKinematics()
    gen = JointTrajectoryGenerator(load_motion_limits(), kin.lower, kin.upper, 1.0 / rate_hz)
    walk = _joint_walk(kin, n, np.random.default_rng(seed))
    gen.reset(robot.HOME_Q)
    every = max(1, int(round(rate_hz / 30.0)))
    gen_times = []
    for k in range(n):
        if k % every == 0:
            gen.set_target(walk[k])
        t0 = time.perf_counter()
        gen.update()
        gen_times.append(time.perf_counter() - t0)
    servo = ArmServo(ServoConfig(rate_hz=rate_hz), kin)
    servo.reset(robot.HOME_Q)
    poses = [kin.fk(q) for q in walk]
    servo_times = []
    for k in range(n):
        now = k / rate_hz
        t0 = time.perf_counter()
        if k % every == 0:
            servo.set_target(poses[k].position, poses[k].quaternion_xyzw, now)
        servo.update(now)
        servo_times.append(time.perf_counter() - t0)
    return {'ruckig_update': _summary_ms(gen_times), 'servo_cycle_incl_ik': _summary_ms(servo_times)}


def bench_ros(seconds: float, rate_hz: float, extra_params=()) -> dict:
    """Jitter of ik_node's command stream measured by a subscriber in this process.

    Starts `python -m rev_ros.nodes.ik_node` on topics namespaced by this process id, feeds it one
    joint state per 20 ms (the arm at home) and records when each joint_ctrl_single arrives.
    """
    import rclpy
    from rev_runtime.executors import make_executor
    from sensor_msgs.msg import JointState

    from rev_msgs_py import qos, topics
    from rev_msgs_py.joint_state import build_joint_state

    ns = f'/ik_bench_{os.getpid()}'
    params = {'rate_hz': rate_hz, 'joint_states_topic': f'{ns}/{topics.JOINT_STATES}',
              'command_topic': f'{ns}/{topics.JOINT_CTRL_SINGLE}',
              'target_topic': f'{ns}/{topics.TARGET_POSE}', 'status_topic': f'{ns}/{topics.IK_STATUS}'}
    cmd = [sys.executable, '-m', 'rev_ros.nodes.ik_node', '--ros-args']
    for key, value in params.items():
        cmd += ['-p', f'{key}:={value}']
    for param in extra_params:
        cmd += ['-p', param]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('ik_bench_listener', context=context)
    executor = make_executor(context)
    executor.add_node(node)
    arrivals, stamps = [], []

    def on_command(msg):
        arrivals.append(time.perf_counter())
        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

    node.create_subscription(JointState, params['command_topic'], on_command, qos.COMMANDS)
    states = node.create_publisher(JointState, params['joint_states_topic'], qos.STATE)
    state = build_joint_state(list(robot.ARM_JOINTS) + [robot.GRIPPER_JOINT],
                              np.append(robot.HOME_Q, 0.0))
    try:
        deadline, next_state = time.monotonic() + 60.0, 0.0
        while (len(arrivals) < 20 or time.monotonic() < next_state) and time.monotonic() < deadline:
            if time.monotonic() >= next_state:
                states.publish(state)
                next_state = time.monotonic() + 0.02
            executor.spin_once(timeout_sec=0.005)
        arrivals.clear()
        stamps.clear()
        done = rclpy.Future()
        node.create_timer(seconds, lambda: done.set_result(True))
        executor.spin_until_future_complete(done)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        proc.terminate()
        proc.wait(timeout=10)
    gaps, stamp_gaps = np.diff(arrivals), np.diff(stamps)
    if gaps.size < 2:
        return {'error': 'no command stream received'}
    period = 1.0 / rate_hz
    return {'rate_hz_measured': float(1.0 / np.mean(gaps)), 'messages': int(len(arrivals)),
            'arrival_period_deviation': _summary_ms(np.abs(gaps - period)),
            'stamp_period_deviation': _summary_ms(np.abs(stamp_gaps - period)),
            'gap_max_ms': float(1000 * gaps.max())}


def run(args) -> int:
    """Print the figures and write them to args.out as JSON."""
    figures = {'machine': f'{os.cpu_count()} CPUs, python {sys.version.split()[0]}',
               'load_average_1min': os.getloadavg()[0],
               'ik_new_target': bench_ik(args.targets, args.seed)}
    figures.update(bench_cycles(args.cycles, args.seed, args.rate_hz))
    if args.ros:
        figures['ros_jitter'] = bench_ros(args.ros_seconds, args.rate_hz, args.ik_param)
    text = json.dumps(figures, indent=2)
    print(text)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return 0


if __name__ == '__main__':  # allow `python -m rev_ros.bench.ik`
    import argparse
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--out', default='out/bench/ik.json')
    add_arguments(parser)
    sys.exit(run(parser.parse_args()))
