"""`rev record-demos`: scripted-expert demonstrations in simulation, one rosbag2 per episode.

Runs the fast in-process path (SimWorld + ArmServo + ScriptedExpert, no ROS) with recording on,
keeps successful episodes (all with --keep-failed) and writes DIR/summary.json.
"""
import json
import time
from pathlib import Path

SUMMARY_FILE = 'summary.json'


def add_parser(sub):
    """Register `rev record-demos`."""
    p = sub.add_parser('record-demos', help='record scripted-expert demonstrations as rosbag2 bags',
                       description=__doc__)
    p.add_argument('--task', required=True, help='task name (config/tasks/<task>.yaml, -via variants too)')
    p.add_argument('--episodes', type=int, required=True, help='episodes to run (seeds seed0 .. seed0+K-1)')
    p.add_argument('--out', required=True, help='output folder (one bag directory per episode)')
    p.add_argument('--seed0', type=int, default=0, help='first seed (default 0)')
    p.add_argument('--keep-failed', action='store_true', help='also write episodes the expert failed')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap', help='rosbag2 storage (default mcap)')
    p.add_argument('--camera-rate', type=float, default=30.0, help='camera frame rate of the bags, Hz (default 30)')
    p.add_argument('--no-depth', action='store_true', help='leave the depth stream out')
    p.add_argument('--no-compress', action='store_true',
                   help='write uncompressed MCAP chunks (default: zstd, ~25x smaller; sqlite3 is never compressed)')
    p.add_argument('--as-teleop', action='store_true',
                   help='write the bags as `ros2 bag record` of a teleoperated PiPER records them: vendor joint '
                        'names, the leader arm on joint_ctrl_single, RealSense topics, /tf_static, no tcp '
                        'targets and no custom_data (rev_ros.bags.teleop)')
    p.add_argument('--color-format', choices=('raw', 'png', 'jpeg'), default='png',
                   help='colour stream of --as-teleop bags: Image (raw) or CompressedImage (default png)')
    p.set_defaults(func=run)


def bag_name(task: str, seed: int) -> str:
    """Directory name of one episode's bag."""
    return f'{task}_seed{seed:05d}'


def _dir_size_mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob('*') if f.is_file()) / 1e6


class _Rollouts:
    """The simulated world, servo and expert, built once and reused for every seed."""

    def __init__(self, task_name: str):
        from rev_ros.arm.kinematics import PiperKinematics
        from rev_ros.arm.servo import ArmServo, ServoConfig
        from sim_bridge.tasks import load_task
        from sim_bridge.world import SimWorld
        self.world = SimWorld(load_task(task_name))
        self.servo = ArmServo(ServoConfig(rate_hz=self.world.sim.physics_hz), PiperKinematics())

    def episode(self, seed: int, camera_rate_hz: float):
        from rev_ros.rollout.inprocess import ExpertController, run_episode
        return run_episode(self.world, ExpertController(self.world), self.servo, seed, record=True,
                           camera_rate_hz=camera_rate_hz, image_every_chunk=False)

    def close(self):
        self.world.close()


def record(task: str, episodes: int, out, seed0: int = 0, keep_failed: bool = False, storage: str = 'mcap',
           camera_rate_hz: float = 30.0, depth: bool = True, compress: bool = True, progress: bool = True,
           as_teleop: bool = False, color_format: str = 'png') -> dict:
    """Run the expert on `episodes` seeds and write the bags.

    Args:
        task: task name (config/tasks/<task>.yaml; '-via' variants too).
        episodes: number of seeds, seed0 .. seed0 + episodes - 1.
        out: output folder; bags are out/<task>_seed<NNNNN>.
        seed0: first seed.
        keep_failed: also write the episodes the expert failed (metadata success = false).
        storage: 'mcap' or 'sqlite3'.
        camera_rate_hz: camera frame rate of the log, Hz.
        depth: record the depth stream.
        compress: zstd MCAP chunks (ignored for sqlite3).
        progress: show a tqdm bar.
        as_teleop: write teleoperation-style bags (`rev_ros.bags.teleop`) instead of the project layout.
        color_format: colour stream of teleoperation bags: 'raw', 'png' or 'jpeg'.

    Returns:
        The summary dict also written to out/summary.json.
    """
    from tqdm import tqdm

    from rev_ros.bags import write_episode
    from rev_ros.bags.teleop import write_teleop_episode
    out = Path(out)
    seeds = list(range(seed0, seed0 + episodes))
    clash = [bag_name(task, s) for s in seeds if (out / bag_name(task, s)).exists()]
    if clash:
        raise FileExistsError(f'{out} already holds {clash[:3]}...; choose another --out or --seed0')
    out.mkdir(parents=True, exist_ok=True)
    t_start, success, kept, walls, sizes = time.perf_counter(), {}, [], [], []
    rollouts = _Rollouts(task)
    try:
        bar = tqdm(seeds, desc=f'record {task}', disable=not progress, unit='ep')
        for seed in bar:
            t0 = time.perf_counter()
            result = rollouts.episode(seed, camera_rate_hz)
            success[seed] = bool(result.success)
            if result.success or keep_failed:
                log = result.log
                if not depth:
                    log.depth = None
                if as_teleop:
                    bag = write_teleop_episode(out / bag_name(task, seed), log, rollouts.servo.ik, color_format,
                                               storage, compress)
                else:
                    bag = write_episode(out / bag_name(task, seed), log, storage=storage,
                                        compress=compress and storage == 'mcap')
                kept.append(bag.name)
                sizes.append(_dir_size_mb(bag))
            walls.append(time.perf_counter() - t0)
            bar.set_postfix(success=f'{sum(success.values())}/{len(success)}')
    finally:
        rollouts.close()
    n_ok = sum(success.values())
    summary = {
        'task': task, 'seeds': seeds, 'success': {str(s): ok for s, ok in success.items()},
        'successes': n_ok, 'success_rate': n_ok / max(len(seeds), 1), 'kept_bags': kept,
        'dropped_failed': 0 if keep_failed else len(seeds) - n_ok, 'storage': storage,
        'compressed': compress and storage == 'mcap', 'camera_rate_hz': camera_rate_hz, 'depth': depth,
        'layout': f'teleop ({color_format} colour)' if as_teleop else 'rev',
        'wall_s': time.perf_counter() - t_start, 'wall_s_per_episode': sum(walls) / max(len(walls), 1),
        'bag_mb_mean': sum(sizes) / len(sizes) if sizes else 0.0}
    (out / SUMMARY_FILE).write_text(json.dumps(summary, indent=2))
    return summary


def run(args) -> int:
    """Entry of `rev record-demos`; returns 0 when at least one bag was written."""
    if args.episodes < 1 or args.camera_rate <= 0:
        print('rev record-demos: --episodes must be >= 1 and --camera-rate > 0')
        return 2
    try:
        s = record(args.task, args.episodes, args.out, args.seed0, args.keep_failed, args.storage,
                   args.camera_rate, depth=not args.no_depth, compress=not args.no_compress,
                   as_teleop=args.as_teleop, color_format=args.color_format)
    except (FileExistsError, FileNotFoundError, ValueError) as err:
        print(f'rev record-demos: {err}')
        return 2
    print(f'expert success rate on {s["task"]}: {s["successes"]}/{len(s["seeds"])} = {s["success_rate"]:.0%}')
    if s['dropped_failed']:
        print(f'dropped {s["dropped_failed"]} failed episode(s) (use --keep-failed to keep them)')
    print(f'wrote {len(s["kept_bags"])} bag(s) to {args.out} ({s["bag_mb_mean"]:.1f} MB each, '
          f'{s["wall_s_per_episode"]:.1f} s per episode); summary in {Path(args.out) / SUMMARY_FILE}')
    return 0 if s['kept_bags'] else 1
