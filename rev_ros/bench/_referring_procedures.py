"""How `rev bench referring` publishes its points: the two procedures of `--procedure`.

`mid_episode` (the default): `--per-episode` points per episode, each published `--settle` s
after the one before was passed (a /sim/reset + /rev/reset between episodes).
`reset`: every point starts from a fresh episode, as a user driving the nodes does: /sim/reset,
/rev/reset, a random wait of `--reset-wait` s (uniform, seeded by `--seed`), then the point.
A reset under a live stream makes the arm jump: policy_node stops streaming until ik_node has
braked (its stale stop) and ramped its command to the measured joints. A point published while
that lasts is `held_at_publish`: its row says when the stream resumed (`resumed_ms`), counts its
gaps and stale stops from then on, and counts the reset's own stale stops apart.
"""
import time

import numpy as np

PROCEDURES = ('mid_episode', 'reset')
HELD_S = 0.15  # no target in this long before the publish: the stream was stopped then


def add_arguments(parser) -> None:
    parser.add_argument('--procedure', choices=PROCEDURES, default='mid_episode',
                        help='mid_episode: --per-episode points per episode; reset: /sim/reset + /rev/reset '
                             'before every point, published --reset-wait s after them')
    parser.add_argument('--reset-wait', type=float, nargs=2, default=(0.6, 1.8), metavar=('MIN', 'MAX'),
                        help='reset procedure: s between the /rev/reset reply and the point (uniform)')


def _spin(executor, seconds=0.0, until=None, timeout=None):
    end = time.monotonic() + (timeout if until is not None else seconds)
    while time.monotonic() < end:
        if until is not None and until():
            return True
        executor.spin_once(timeout_sec=0.01)
    return until() if until is not None else True


def _call(executor, client):
    from rev_ros.nodes.services import call_trigger
    return call_trigger(client, executor, timeout_s=30.0)


def _passed(probe) -> bool:
    return 'True' in str(probe.policy.get('passed', ''))


def _dry_ticks(probe) -> int:
    """policy_node's count of stream ticks with no target queued while a plan was coming."""
    return int(probe.policy.get('dry_ticks', 0) or 0)


def run_points(executor, probe, procs, points, args, measure, report) -> list:
    """Publish `points` by `args.procedure`; `measure(point, t_pub, t_end, t_pub_wall, held)`
    makes each point's row, `report(n, row)` prints it. Returns the rows."""
    from rev_ros.bench.referring import stale_stop_times
    from rev_msgs_py.geometry import make_point_stamped
    rng = np.random.default_rng(args.seed)
    low, high = sorted(getattr(args, 'reset_wait', (0.6, 1.8)))
    rows = []
    for n, point in enumerate(points):
        procs.check_alive()
        wait_s = t_reset = None
        if args.procedure == 'reset':
            t_reset = time.monotonic()
            _call(executor, probe.sim_reset)
            _call(executor, probe.policy_reset)
            wait_s = float(rng.uniform(low, high))
            _spin(executor, wait_s)
        elif n % args.per_episode == 0 or probe.policy.get('state') == 'done':
            if n % args.per_episode == 0:
                _call(executor, probe.sim_reset)
                _spin(executor, 0.5)
            _call(executor, probe.policy_reset)
            _spin(executor, 1.0)
        t_pub, t_pub_wall, dry_before = time.monotonic(), time.time(), _dry_ticks(probe)
        probe.point_pub.publish(make_point_stamped(point))
        _spin(executor, 0.3)
        _spin(executor, until=lambda: _passed(probe), timeout=args.point_timeout)
        _spin(executor, args.settle)
        held = t_reset is not None and not any(t_pub - HELD_S <= t <= t_pub for t, _ in probe.targets)
        row = measure(point, t_pub, time.monotonic(), t_pub_wall, held)
        row['dry_ticks'] = _dry_ticks(probe) - dry_before
        if t_reset is not None:
            until = t_pub + (row['resumed_ms'] or 0.0) / 1000.0
            row['reset_wait_s'] = wait_s
            row['reset_stale_stops'] = sum(1 for t in stale_stop_times(probe.ik_codes) if t_reset <= t < until)
        rows.append(row)
        report(n, row)
    return rows
