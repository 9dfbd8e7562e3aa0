"""`rev bags export-lerobot DIR OUT`: write demonstration bags as a LeRobotDataset (v3.0).

The dataset trains LeRobot's ACT / Diffusion Policy: one frame per camera frame, the measured
joints + gripper as observation.state, the held joint command as action, the colour camera as an
h264 video. Unreadable bags and unusable episodes are skipped with a warning line each.
"""
from pathlib import Path


def add_export_parser(sub):
    """Register `export-lerobot` on a `rev bags` sub-parser group."""
    p = sub.add_parser('export-lerobot', help='write demonstration bags as a LeRobotDataset (v3.0)',
                       description=__doc__)
    p.add_argument('dir', metavar='DIR', help='folder of episode bags')
    p.add_argument('out', metavar='OUT', help='dataset root to create (must not exist, or be empty)')
    p.add_argument('--task-text', default=None,
                   help='task prompt of every episode (default: the task each bag records)')
    p.add_argument('--fps', type=int, default=None,
                   help='frames per second of the dataset (default: the camera rate)')
    p.set_defaults(func=run_export)
    return p


def run_export(args) -> int:
    """0 when every bag was exported, 1 when some were skipped, 2 when nothing could be exported."""
    from rev_ros.bags.lerobot_export import export_lerobot
    try:
        summary = export_lerobot(args.dir, args.out, task_text=args.task_text, fps=args.fps)
    except (FileNotFoundError, FileExistsError, ValueError) as err:
        print(f'rev bags export-lerobot: {err}')
        return 2
    if not summary['episodes']:
        print(f'rev bags export-lerobot: no episode under {args.dir} could be exported '
              f'({summary["skipped"]} skipped); nothing written')
        return 2
    tasks = ', '.join(repr(t) for t in summary['tasks'])
    print(f'exported {summary["episodes"]} episode(s), {summary["frames"]} frames at {summary["fps"]} fps '
          f'to {Path(summary["out"])} (tasks: {tasks}); skipped {len(summary["skipped_bags"])} bag(s) '
          f'and {len(summary["skipped_episodes"])} episode(s)')
    return 1 if summary['skipped'] else 0
