"""The `rev demo` main job: the unsteered episode of the seed first (in process, `demo.scene`),
then the three nodes over DDS through one episode with the referring point published part-way (a
planner stand-in); the video, plot and result show both paths (`demo.outputs`).

`run_episode` is the episode orchestration shared by `rev demo` and `rev eval --ros`.
Every process is shut down cleanly, also on Ctrl-C.
"""
import json
import time
from pathlib import Path

import numpy as np

from rev_msgs_py import topics
from rev_ros.demo.scene import UNSTEERED_SOURCE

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


def _scene(args, checkpoint):
    """The DemoScene of the run (point and unsteered path), or a bare one with --no-point."""
    from rev_ros.demo.scene import DemoScene, make_scene
    if args.no_point:
        return DemoScene(None, 'none', sample_via_point(args.task, args.seed)[1])
    print(f'[rev demo] unsteered episode first (seed {args.seed}): {UNSTEERED_SOURCE}', flush=True)
    scene = make_scene(args.task, args.seed, checkpoint, args.point)
    outcome = 'SUCCESS' if scene.unsteered_task_success else 'FAILED'
    print(f'[rev demo] unsteered: task {outcome}, misses the {scene.kind} point '
          f'{np.round(scene.point, 3).tolist()} by {100 * scene.unsteered_miss_m:.1f} cm', flush=True)
    return scene


def _start_click(args, procs) -> None:
    if args.no_click:
        return
    procs.start('image_click_to_point', 'rev_ros.nodes.image_click_to_point', [])
    print(f'[rev demo] image_click_to_point runs: a click in `rqt_image_view /{topics.COLOR_IMAGE}` '
          f'(mouse click box ticked) steers', flush=True)


def run_demo(args) -> int:
    """Run the demo (args: the `rev demo` namespace); returns 0 when it ran to the end (whatever the
    task outcome), 1 on errors."""
    import rclpy
    from rev_ros.demo.observer import DemoObserver
    from rev_ros.demo.outputs import print_result, write_outputs
    from rev_ros.demo.processes import NodeProcesses, ros_env
    from rev_runtime.executors import make_executor
    out = Path(args.out)
    checkpoint = _checkpoint(args, args.task)
    try:
        scene = _scene(args, checkpoint)
    except RuntimeError as err:
        print(f'[rev demo] failed: {err}', flush=True)
        return 1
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
            _start_click(args, procs)
            print('[rev demo] steered episode over DDS (three node processes)', flush=True)
            wall = run_episode(args, observer, executor, procs, scene.point)
            codes = procs.stop()
        result = write_outputs(args, observer, scene, out)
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
