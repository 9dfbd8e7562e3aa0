"""The `rev demo` main job over DDS: start the three nodes, run one episode with a referring
point published part-way (a planner stand-in), write the video, plot and result.

`run_episode` is the episode orchestration shared by `rev demo` and `rev eval --ros`.
Every process is shut down cleanly, also on Ctrl-C.
"""
import json
import time
from pathlib import Path

import numpy as np

NODES = (
    ('sim_bridge_node', 'sim_bridge.node'),
    ('ik_node', 'rev_ros.nodes.ik_node'),
    ('policy_node', 'rev_ros.nodes.policy_node'),
)


def sample_via_point(task_name: str, seed: int) -> tuple:
    """The planner stand-in: (via point (3,), initial object position (3,)) for this scene."""
    from sim_bridge.referring_points import episode_via_point
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    task = load_task(task_name)
    world = SimWorld(task)
    try:
        world.reset(seed)
        point = episode_via_point(world, seed)
        return np.asarray(point, dtype=float), world.object_position().copy()
    finally:
        world.close()


def _checkpoint(args, task: str) -> Path:
    from rev_ros.paths import checkpoint_path
    path = Path(args.checkpoint) if args.checkpoint else checkpoint_path(task)
    if not (path / 'config.json').is_file():
        raise SystemExit(f'rev demo: no checkpoint at {path} (config.json missing); '
                         f'train one with `rev record-demos` + `rev train` or pass --checkpoint')
    return path


def _spin_until(executor, condition, timeout_s: float, procs, what: str):
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out after {timeout_s:.0f} s waiting for {what}')
        procs.check_alive()
        executor.spin_once(timeout_sec=0.05)


def _spin_for(executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)


def run_episode(args, observer, executor, procs, point):
    """Wait for the nodes, reset sim and policy, publish `point` after `args.point_delay` s and
    spin until the policy reports `done`; returns the episode wall time, s.

    Args:
        args: namespace with task, seed, point_delay (s), timeout (s).
        observer: the DemoObserver node spun by `executor`.
        procs: the NodeProcesses running the stack (checked alive while waiting).
        point: (3,) referring point in base_link, m, or None for the plain task.
    """
    _spin_until(executor, observer.inputs_ready, 90.0, procs, 'camera, policy and task status')
    observer.call(observer.sim_reset, executor)
    _spin_for(executor, 0.5)
    observer.recording = True
    observer.call(observer.policy_reset, executor)
    start = time.monotonic()
    published = point is None
    print(f'[rev demo] episode running (task {args.task}, seed {args.seed})', flush=True)

    def finished():
        nonlocal published
        if not published and time.monotonic() - start >= args.point_delay:
            observer.publish_point(point)
            published = True
            print(f'[rev demo] planner stand-in published referring point {np.round(point, 3).tolist()}',
                  flush=True)
        return published and observer.policy_status.get('state') == 'done'

    _spin_until(executor, finished, args.timeout, procs, 'the policy to finish the episode')
    _spin_for(executor, 1.5)  # let the arm settle and the last task status arrive
    observer.recording = False
    return time.monotonic() - start


def write_outputs(args, observer, point, object_position, out: Path) -> dict:
    from rev_ros.demo.artifacts import annotate_frame, min_distance, plot_path, write_video
    from sim_bridge.camera import Camera
    from sim_bridge.sim_config import load_sim_config
    camera = Camera(load_sim_config().camera)
    tcp = observer.tcp_path()
    frames = [annotate_frame(rgb, camera.project, point if point is not None else None, anchors, k,
                             tcp[:n] if n else None, text=f't={t - observer.frames[0][0]:.1f}s')
              for t, rgb, n, anchors, k in observer.frames]
    video = write_video(frames, out / 'demo.mp4') if frames else None
    distance = min_distance(tcp, point) if point is not None and len(tcp) else None
    success = observer.task_status.get('success_so_far', observer.task_status.get('success', 'False'))
    task_ok = str(success).lower() == 'true'
    plot = plot_path(tcp, out / 'tcp_path.png', point, object_position, observer.anchors,
                     title=f'{args.task} seed {args.seed}: task {"succeeded" if task_ok else "failed"}'
                     + (f', min distance to point {100 * distance:.1f} cm' if distance is not None else ''))
    return {'task': args.task, 'seed': args.seed, 'task_success': task_ok,
            'referring_point': None if point is None else point.tolist(),
            'min_distance_m': distance, 'passed_point': None if distance is None else distance <= 0.05,
            'video': str(video) if video else None, 'plot': str(plot), 'frames': len(frames)}


def run_demo(args) -> int:
    """Run the demo (args: the `rev demo` namespace); returns 0 when it ran to the end (whatever the task outcome), 1 on errors."""
    import rclpy
    from rev_msgs_py.executors import make_executor
    from rev_ros.demo.observer import DemoObserver
    from rev_ros.demo.processes import NodeProcesses, ros_env
    out = Path(args.out)
    checkpoint = _checkpoint(args, args.task)
    point, object_position = (None, None) if args.no_point else sample_via_point(args.task, args.seed)
    env = ros_env()
    print(f'[rev demo] ROS_DOMAIN_ID={env.get("ROS_DOMAIN_ID", "0 (default)")}, '
          f'discovery {env["ROS_AUTOMATIC_DISCOVERY_RANGE"]}; logs in {out / "logs"}', flush=True)
    ros_args = {
        'sim_bridge_node': ['-p', f'task:={args.task}', '-p', f'seed:={args.seed}'],
        'ik_node': [],
        'policy_node': ['-p', f'checkpoint:={checkpoint}', '-p', 'auto_start:=false'],
    }
    rclpy.init()
    observer = DemoObserver()
    executor = make_executor()
    executor.add_node(observer)
    try:
        with NodeProcesses(out / 'logs', env) as procs:
            for name, module in NODES:
                procs.start(name, module, ros_args[name])
            wall = run_episode(args, observer, executor, procs, point)
            codes = procs.stop()
        result = write_outputs(args, observer, point, object_position, out)
        result.update({'episode_wall_s': round(wall, 2), 'exit_codes': codes, 'checkpoint': str(checkpoint)})
    except KeyboardInterrupt:
        print('\n[rev demo] interrupted: all nodes stopped', flush=True)
        return 130
    except (TimeoutError, RuntimeError) as err:
        print(f'[rev demo] failed: {err}', flush=True)
        return 1
    finally:
        executor.shutdown()
        observer.destroy_node()
        rclpy.try_shutdown()
    (out / 'result.json').write_text(json.dumps(result, indent=2))
    print_result(result)
    return 0


def print_result(result: dict) -> None:
    print('[rev demo] ---------------- result ----------------')
    print(f'  task {result["task"]} (seed {result["seed"]}): '
          f'{"SUCCESS" if result["task_success"] else "FAILED"}')
    if result['min_distance_m'] is not None:
        verdict = 'passed through' if result['passed_point'] else 'missed'
        print(f'  referring point {np.round(result["referring_point"], 3).tolist()}: '
              f'min tcp distance {100 * result["min_distance_m"]:.1f} cm ({verdict}, tolerance 5 cm)')
    print(f'  video: {result["video"]}\n  plot:  {result["plot"]}')
    print(f'  nodes exited with {result["exit_codes"]}')
