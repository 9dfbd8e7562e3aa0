"""`rev demo`: the README's main job.

Rolls the policy out once in process without a point (the unsteered path), then starts
sim_bridge_node, ik_node, policy_node (and image_click_to_point) as separate processes talking over
DDS, resets the task and publishes a referring point part-way through (a planner stand-in: the
seed's `detour` point, which the unsteered path misses by >= 8 cm). It prints both distances to
the point and both task outcomes, and writes an MP4 of the camera view and a PNG of both tcp
paths. Every process is shut down cleanly, also on Ctrl-C. The orchestration lives in
`rev_ros.demo.episode`; this module only parses the arguments.
"""


def add_parser(sub):
    """Register `rev demo`."""
    p = sub.add_parser('demo', help='closed-loop demo: 3 nodes over DDS, a referring point, MP4 + PNG')
    p.add_argument('--task', default='pick_place', help='task to run (needs a matching checkpoint)')
    p.add_argument('--seed', type=int, default=1000, help='scene seed (held out from training)')
    p.add_argument('--checkpoint', default='', help='checkpoint directory (default: the bundled one)')
    p.add_argument('--point-delay', type=float, default=0.3, help='seconds after the start to publish the point')
    p.add_argument('--point', choices=('detour', 'via'), default='detour',
                   help='detour: a point the unsteered path misses by >= 8 cm; via: the -via task\'s Gaussian point')
    p.add_argument('--no-point', action='store_true', help='run the plain task without a referring point')
    p.add_argument('--no-click', action='store_true', help='do not start image_click_to_point')
    p.add_argument('--timeout', type=float, default=60.0, help='seconds before the episode is abandoned')
    p.add_argument('--out', default='out/demo', help='directory for demo.mp4, tcp_path.png, result.json, logs/')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the demo; returns 0 when it ran to the end (whatever the task outcome), 1 on errors."""
    from rev_ros.demo.episode import run_demo
    return run_demo(args)
