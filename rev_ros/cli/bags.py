"""`rev bags`: look at recorded bags before training on them, and export them for other tools.

  rev bags inspect DIR            a readiness table per bag (profile, streams, episodes, camera)
  rev bags export-lerobot DIR OUT the demonstrations as a LeRobotDataset (v3 layout)
"""
import numpy as np


def add_parser(sub):
    """Register `rev bags` and its sub-commands."""
    import argparse
    p = sub.add_parser('bags', help='inspect recorded bags, export them as a LeRobotDataset', description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    bsub = p.add_subparsers(dest='bags_command', required=True)
    ins = bsub.add_parser('inspect', help='readiness report per bag; exit 1 when nothing is trainable',
                          description='For each bag under DIR: the bag profile it matches, each stream\'s '
                                      'count, rate and longest gap, the episodes found, the camera and its '
                                      'extrinsics, and what training would still need.')
    ins.add_argument('dir', help='a bag directory or a folder of bags')
    ins.add_argument('--labels', choices=('commanded', 'measured'), default='commanded',
                     help='the action labels training will use (default commanded)')
    ins.add_argument('--recover', action='store_true', help='index bags without metadata.yaml, salvage unclosed MCAP')
    from rev_ros.cli.train import add_bag_arguments
    add_bag_arguments(ins)
    ins.set_defaults(func=run_inspect)
    try:
        from rev_ros.cli.bags_export import add_export_parser
    except ModuleNotFoundError:
        return
    add_export_parser(bsub)


def stream_stats(times) -> str:
    """'count @ rate Hz, gap max s' of a stream's stamps, or '-' when empty."""
    t = np.asarray(times, np.float64)
    if len(t) < 2:
        return f'{len(t)}' if len(t) else '-'
    dt = np.diff(np.sort(t))
    rate = 1.0 / np.median(dt) if np.median(dt) > 0 else float('inf')
    return f'{len(t)} @ {rate:.0f} Hz, gap {dt.max():.2f} s'


def needs(log, labels: str) -> list:
    """What a log lacks for training with `labels` (empty when trainable with the rgb encoder)."""
    lacks = []
    if len(log.joint_times) < 2:
        lacks.append('joint states (>= 2)')
    if not len(log.image_times):
        lacks.append('colour frames')
    if labels == 'commanded' and (log.targets is None or len(log.targets) < 2) and len(log.cmd_times) < 2:
        lacks.append('joint commands or tcp targets (commanded labels)')
    return lacks


def _points_note(log) -> str:
    """Whether the points encoder could train on the log too."""
    if log.depth is None or log.camera is None:
        return 'no depth/camera_info: rgb encoder only'
    if not np.all(np.isfinite(log.camera.base_T_camera)):
        return 'no extrinsics (no /tf_static chain, no calibration): rgb encoder only'
    return 'rgb and points encoders'


def inspect_bag(bag, args, profile, rule) -> tuple:
    """(table rows for the bag, number of trainable episodes)."""
    from rev_ros.bags import BagError
    from rev_ros.bags.read import read_episodes
    cuts = []
    try:
        logs = read_episodes(bag, recover=args.recover, profile=profile, rule=rule, report=cuts.append)
    except BagError as err:
        return [(str(bag), 'NOT USABLE', err.reason)], 0
    if not logs:
        return [(str(bag), 'NOT USABLE', 'no episode long enough after splitting')], 0
    first = logs[0]
    rows = [(str(bag), 'profile', first.provenance.get('bag_profile', '?'))]
    rows += [('', 'cut', c.split(': ', 1)[-1]) for c in cuts]
    joint_t = np.concatenate([lg.joint_times for lg in logs])
    rows.append(('', 'joint states', stream_stats(joint_t)))
    rows.append(('', 'joint commands', stream_stats(np.concatenate([lg.cmd_times for lg in logs]))))
    rows.append(('', 'colour', stream_stats(np.concatenate([lg.image_times for lg in logs]))))
    rows.append(('', 'depth', 'yes' if first.depth is not None else '-'))
    if first.targets is not None:
        rows.append(('', 'tcp targets', stream_stats(np.concatenate([lg.target_times for lg in logs]))))
    cam = first.camera
    h, w = first.rgb.shape[1:3]
    rows.append(('', 'camera', f'{w}x{h} px; extrinsics from {first.provenance.get("extrinsics") or "nowhere"}'
                 + ('' if cam is not None else '; no camera_info')))
    rows.append(('', 'encoders', _points_note(first)))
    trainable = 0
    for i, lg in enumerate(logs):
        lacks = needs(lg, args.labels)
        trainable += not lacks
        rows.append(('', f'episode {i}', f'{lg.duration:.1f} s, {len(lg.image_times)} frames'
                     + (f'; MISSING {", ".join(lacks)}' if lacks else '; trainable')))
    skipped = first.metadata.get('skipped_messages')
    if skipped:
        rows.append(('', 'skipped messages', ', '.join(f'{k}: {v}' for k, v in skipped.items())))
    return rows, trainable


def _table(rows) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(2)]
    return '\n'.join(f'{a:<{widths[0]}}  {b:<{widths[1]}}  {c}' for a, b, c in rows)


def run_inspect(args) -> int:
    """Entry of `rev bags inspect`: 0 when some episode is trainable, 1 when none, 2 for bad input."""
    from rev_ros.bags import find_bags
    from rev_ros.cli.train import bag_reading
    try:
        profile, rule = bag_reading(args)
        bags = find_bags(args.dir)
    except (FileNotFoundError, ValueError) as err:
        print(f'rev bags inspect: {err}')
        return 2
    if not bags:
        print(f'rev bags inspect: no bags under {args.dir}')
        return 1
    rows, trainable, usable = [('bag', 'item', 'value')], 0, 0
    for bag in bags:
        r, n = inspect_bag(bag, args, profile, rule)
        rows += r
        trainable += n
        usable += n > 0
    print(_table(rows))
    print(f'{trainable} trainable episode(s) in {usable} of {len(bags)} bag(s) ({args.labels} labels)')
    return 0 if trainable else 1
