"""Cut a session bag (many demonstrations in one recording) into episodes.

Three cues, in this order of precedence:
- episode markers on a topic the user publishes from a button or a pedal: a std_msgs/Empty
  starts a new episode; a std_msgs/Bool True starts one and False ends it;
- the gripper cycle: an episode ends once the gripper has closed and opened again, cut where
  the arm moves least before the next close;
- an idle gap: the arm still (or no joint states at all) for at least `gap_s`, cut in its middle.
"""
from dataclasses import dataclass, replace

import numpy as np

from rev_ros.arm import robot
from rev_ros.rollout.episode_log import EpisodeLog

STILL_RAD_S = 0.02  # joint speed below which the arm counts as still, rad/s
MIN_EPISODE_S = 1.0  # shorter pieces are dropped (a double press, a twitch)
HOLE_S = 0.5  # a pause in the joint stream this long counts as still


@dataclass
class SplitRule:
    """How to split a bag.

    Args:
        markers: cut at the profile's episode-marker stream when the bag holds one.
        gripper_cycle: cut after each close-open cycle of the gripper.
        gap_s: cut at idle stretches of at least this many seconds (None: never).
        marker_topic: the marker topic, instead of the profile's.
    """

    markers: bool = True
    gripper_cycle: bool = False
    gap_s: float | None = None
    marker_topic: str | None = None


def _cut(a, times, t0, t1):
    if a is None or times is None:
        return a, times
    keep = (np.asarray(times) >= t0) & (np.asarray(times) < t1)
    return np.asarray(a)[keep], np.asarray(times)[keep]


def slice_log(log: EpisodeLog, t0: float, t1: float) -> EpisodeLog:
    """The part of `log` with stamps in [t0, t1) s (camera model and metadata kept, the span in provenance)."""
    jkeep = (log.joint_times >= t0) & (log.joint_times < t1)
    ikeep = (log.image_times >= t0) & (log.image_times < t1)
    cmd, ct = _cut(log.cmd, log.cmd_times, t0, t1)
    targets, tt = _cut(log.targets, log.target_times, t0, t1)
    objects, ot = _cut(log.object_poses, log.object_times, t0, t1)
    return replace(log, joint_times=log.joint_times[jkeep], q=log.q[jkeep], qd=log.qd[jkeep],
                   gripper=log.gripper[jkeep], cmd_times=ct, cmd=cmd.reshape(-1, 7),
                   image_times=log.image_times[ikeep], rgb=log.rgb[ikeep],
                   depth=None if log.depth is None else log.depth[ikeep],
                   target_times=tt, targets=targets, object_times=ot, object_poses=objects,
                   provenance={**log.provenance, 'segment': [float(t0), float(t1)]})


def marker_spans(times, values, t_end: float) -> list:
    """[(t0, t1)] episodes from marker (time, value) pairs: True starts, False ends."""
    spans, start = [], None
    for t, v in zip(times, values):
        if v:
            if start is not None:
                spans.append((start, t))
            start = t
        elif start is not None:
            spans.append((start, t))
            start = None
    if start is not None:
        spans.append((start, t_end))
    return spans


def _closed(log: EpisodeLog) -> tuple:
    """(times, closed (bool)) from the commanded opening, else the measured one."""
    threshold = 0.5 * robot.GRIPPER_MAX_M
    if len(log.cmd_times):
        return log.cmd_times, log.cmd[:, 6] < threshold
    return log.joint_times, log.gripper < threshold


def _speed(log: EpisodeLog) -> np.ndarray:
    """(T,) largest joint speed at each joint sample, rad/s (finite differences)."""
    if len(log.joint_times) < 2:
        return np.zeros(len(log.joint_times))
    dq = np.abs(np.diff(log.q, axis=0)).max(axis=1) / np.maximum(np.diff(log.joint_times), 1e-6)
    return np.append(dq, dq[-1])


def still_stretches(log: EpisodeLog, lo: float = -np.inf, hi: float = np.inf) -> list:
    """[(t0, t1)] stretches within (lo, hi) where the arm is still or no joint states arrive."""
    t = log.joint_times
    if len(t) < 2:
        return []
    speed = _speed(log)
    still = (speed[:-1] < STILL_RAD_S) | (np.diff(t) > HOLE_S)  # per interval between samples
    inside = (t[:-1] > lo) & (t[1:] < hi)
    out, start = [], None
    for i, s in enumerate(np.append(still & inside, False)):
        if s and start is None:
            start = i
        elif not s and start is not None:
            out.append((float(t[start]), float(t[i])))
            start = None
    return out


def gripper_cuts(log: EpisodeLog) -> list:
    """Cut times after each close-open cycle: the middle of the longest still stretch before the
    next close (the operator back at the start pose), else the end of the bag."""
    times, closed = _closed(log)
    edges = np.diff(closed.astype(int))
    closes, opens = times[1:][edges == 1], times[1:][edges == -1]
    cuts = []
    for t_open in opens:
        if not len(closes[closes < t_open]):
            continue  # opened without having closed: not a cycle
        later = closes[closes > t_open]
        if not len(later):
            continue  # the last cycle: the bag's end closes it
        stretches = still_stretches(log, t_open, later[0])
        if stretches:
            a, b = max(stretches, key=lambda ab: ab[1] - ab[0])
            cuts.append(0.5 * (a + b))
        else:
            cuts.append(float(0.5 * (t_open + later[0])))
    return cuts


def gap_cuts(log: EpisodeLog, gap_s: float) -> list:
    """Middles of the stretches of at least `gap_s` where the arm is still or no joints arrive."""
    t0, t1 = float(log.joint_times[0]), float(log.joint_times[-1]) if len(log.joint_times) else 0.0
    return [0.5 * (a + b) for a, b in still_stretches(log) if b - a >= gap_s and a > t0 and b < t1]


def split_log(log: EpisodeLog, marker, rule: SplitRule) -> tuple:
    """([EpisodeLog], how) where how names the cue used ('' and [log] when unsplit).

    Args:
        log: the whole bag.
        marker: (times, values) of the episode-marker stream, or None.
        rule: which cues to use.
    """
    streams = (log.joint_times, log.cmd_times, log.image_times, log.target_times)
    stamps = [a for a in streams if a is not None and len(a)]
    t_begin, t_end = min(float(a.min()) for a in stamps), max(float(a.max()) for a in stamps) + 1e-6
    if rule.markers and marker is not None and len(marker[0]):
        spans, how = marker_spans(*marker, t_end), 'episode markers'
    else:
        cuts, how = [], ''
        if rule.gripper_cycle:
            cuts, how = gripper_cuts(log), 'gripper cycle'
        elif rule.gap_s is not None:
            cuts, how = gap_cuts(log, rule.gap_s), f'idle gaps of {rule.gap_s:g} s'
        if not how:
            return [log], ''
        bounds = [t_begin] + [c for c in cuts if t_begin < c < t_end] + [t_end]
        spans = list(zip(bounds[:-1], bounds[1:]))
    pieces = [slice_log(log, a, b) for a, b in spans if b - a >= MIN_EPISODE_S]
    return [p for p in pieces if len(p.joint_times) >= 2 and len(p.image_times)], how
