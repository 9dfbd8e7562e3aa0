"""PolicyController: the ReV policy as a controller of the in-process rollout and of policy_node.

It is the one adapter between `rev_core.policy.RevPolicy` (anchors and fine segments in the
policy's action space) and the robot (tcp targets + gripper opening in m), so the
evaluation and the ROS node run exactly the same code.

Timing (one anchor step i, dt = 1/30 s, N2 fine poses per segment):

    anchor i                          anchor i+1
      |--- pose 1 --- pose 2 --- ... --- pose N2-1 ---|
      ^ step(obs_i) plans here             ^ step(obs_{i+1}) plans here (the node starts it
        (pose 0 == anchor i is not           `lookahead` targets early so streaming never stalls)
         streamed again)

Referring anchors are made for the arm: the segments that end or start at a referring anchor
are time-scaled (rev_ros.rollout.time_scaling) to the tcp speed `referring_max_speed_mps` and
a fraction of the joint speed limits (from the observed joints, when the observation has
`q6`), and the anchor is held for `referring_dwell` targets, so the tracking lag closes at the
point. A scaled segment has more targets than N2 - 1; the anchor stays exact.

Moving points (beyond the paper): when the caller says when each position was seen
(`set_referring_points(..., t=...)`) and the observation says when its chunk starts
(`obs.time_s`), a point that keeps its slot k is aimed at where it will be when the arm gets
there, by constant velocity: p + v * (t_chunk - t_seen + (k - i) * (N2 - 1) * dt + point_lead_s),
v from the positions seen in the last `point_track_s` s, the shift capped at
`max_point_lead_m`. The policy is told the led position for that step only; a reached point
keeps the position its anchor was planned at. Where the point then goes differs from the lead
(a point at slot 1 is planned before any of its motion was seen), the targets around its anchor
follow it when they are streamed (`live_target`, rev_ros.rollout.point_follow).
"""
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rev_ros.arm import robot
from rev_ros.rollout.point_follow import PointTrack, follow_offset, follow_weights, shifted
from rev_ros.rollout.reach_hold import ReachHold, reach_index

if TYPE_CHECKING:  # for the annotation only: importing rev_core loads torch
    from rev_core.closed_loop import ClosedLoopPolicy


@dataclass
class ControllerConfig:
    """Args:
        open_opening_m: gripper opening commanded for the binary action 0 (open).
        closed_opening_m: gripper opening commanded for the binary action 1 (closed).
        control_dt: period of the streamed targets, s.
        time_scale_referring: stretch the segments at a referring anchor (False: as planned).
        referring_max_speed_mps: tcp speed limit on those segments, m/s.
        joint_speed_fraction: fraction of config/motion_limits.yaml's joint speeds allowed there.
        referring_dwell: targets holding a referring anchor once it is reached.
        referring_max_stretch: a time-scaled segment lasts at most this many times its plan
            (16: above the 10x measured for feasible points on lift, ood_0.4 and moving).
        lead_moving_points: aim a moving point at where it will be (module docstring).
        point_lead_s: extra lead beyond the planned time to the anchor (the tracking lag of the
            servo behind its targets), s.
        point_track_s: window of the velocity estimate, s.
        max_point_lead_m: cap of the lead shift, m.
        follow_moving_points: shift the targets around a moving point's anchor to where the
            point is when they are streamed (rev_ros.rollout.point_follow).
        follow_max_offset_m: cap of that shift, m.
        reach: how the last target of a referring anchor's dwell waits for the arm
            (rev_ros.rollout.reach_hold; `reach_index` says which target of a chunk that is).
    """

    open_opening_m: float = robot.GRIPPER_MAX_M
    closed_opening_m: float = 0.0
    control_dt: float = 1.0 / 30.0
    time_scale_referring: bool = True
    referring_max_speed_mps: float = 0.15
    joint_speed_fraction: float = 0.6
    referring_dwell: int = 4
    referring_max_stretch: float = 16.0
    lead_moving_points: bool = True
    point_lead_s: float = 0.1
    point_track_s: float = 0.5
    max_point_lead_m: float = 0.15
    follow_moving_points: bool = True
    follow_max_offset_m: float = 0.08
    reach: ReachHold = ReachHold()


def opening_to_binary(opening_m: float) -> float:
    """Gripper opening (m) -> binary action (1 closed, 0 open), threshold at half range."""
    return 1.0 if opening_m < 0.5 * robot.GRIPPER_MAX_M else 0.0


def depth_frame(obs):
    """The rev_core DepthFrame of an observation with `depth` and `camera` (CameraModel), else None."""
    depth, camera = getattr(obs, 'depth', None), getattr(obs, 'camera', None)
    if depth is None or camera is None:
        return None
    from rev_core.pointcloud import DepthFrame
    return DepthFrame(np.asarray(depth), np.asarray(camera.k), np.asarray(camera.base_T_camera))


class PolicyController:
    """Drive a closed-loop policy (ReV or a baseline) chunk by chunk from robot observations.

    Args:
        policy: a rev_core.closed_loop.ClosedLoopPolicy.
        cfg: gripper mapping, time scaling and moving points.
    """

    def __init__(self, policy: 'ClosedLoopPolicy', cfg: ControllerConfig = ControllerConfig()):
        self.policy = policy
        self.cfg = cfg
        self.last_segment = None
        self.referring_points = []
        self._kin = None
        self._max_qd = None
        self.track = PointTrack()  # the positions given with their times (moving points)
        self._chunk_poses = []     # target poses of the last chunk
        self._follow = None        # per target of it, the points it follows (made by live_target)
        self.reach_index = None    # the target of the last chunk that waits for the arm (cfg.reach)

    @property
    def referring_point(self):
        """The first referring point (3,), or None."""
        return self.referring_points[0] if self.referring_points else None

    def reset(self, obs) -> None:
        """Start an episode from the observed tcp pose (SimObservation-like: tcp_pose, gripper_m)."""
        self.policy.reset(np.asarray(obs.tcp_pose, dtype=float), opening_to_binary(obs.gripper_m))
        self.last_segment = None
        self._chunk_poses, self._follow, self.reach_index = [], None, None
        self.added_steps = 0  # targets added by time scaling this episode (they extend its time limit)
        if self.referring_points:
            self.set_referring_points(self.referring_points)

    def set_referring_point(self, point) -> None:
        """Steer through `point` (3,) in base_link (m), or clear it with None."""
        self.set_referring_points(None if point is None else [point])

    def set_referring_points(self, points, new: bool | None = None, t: float | None = None) -> str:
        """Steer through `points` (M, 3) in order; see RevPolicy.set_referring_points (`new`:
        the caller's own same-list decision, None = the distance rule; `t`: when the points were
        at these positions, s, on the clock of `obs.time_s`, for the lead of moving points)."""
        self.referring_points = [] if points is None else [np.asarray(p, dtype=float) for p in points]
        setter = getattr(self.policy, 'set_referring_points', None)
        if setter is None:
            self.policy.set_referring_point(self.referring_point)  # a single-point policy
            outcome = 'new'
        else:
            outcome = setter(self.referring_points, new=new)
        self._track(outcome, t)
        return outcome

    def _track(self, outcome: str, t: float | None) -> None:
        """Keep the positions seen over the last point_track_s s of the same list."""
        self.track.window_s = self.cfg.point_track_s
        if t is None or not self.referring_points or outcome != 'retargeted':
            self.track.clear()
        if t is not None and self.referring_points:
            self.track.add(t, np.stack(self.referring_points))

    def point_velocity(self) -> np.ndarray | None:
        """(M, 3) velocity of the points, m/s, from the positions seen (None: too few, < 50 ms)."""
        return self.track.velocity()

    def _led_points(self, obs) -> list | None:
        """The points shifted to where they will be when the arm reaches their anchors, or None
        (no lead: off, not moving, no times, or a policy without slots)."""
        pol, t_chunk = self.policy, getattr(obs, 'time_s', None)
        ks, n2 = getattr(pol, 'ks', None), getattr(pol, 'n2', None)
        v = self.point_velocity() if self.cfg.lead_moving_points else None
        if v is None or t_chunk is None or ks is None or n2 is None or getattr(pol, '_restart', False) \
                or len(ks) != len(self.referring_points):
            return None
        i, t_seen = pol.i, self.track.seen[-1][0]
        led = []
        for j, p in enumerate(self.referring_points):
            k = ks[j]
            if k is None or k <= i or not np.all(np.isfinite(v[j])):
                led.append(p)
                continue
            ahead = float(t_chunk) - t_seen + (k - i) * (n2 - 1) * self.cfg.control_dt + self.cfg.point_lead_s
            shift = v[j] * max(ahead, 0.0)
            norm = float(np.linalg.norm(shift))
            if norm > self.cfg.max_point_lead_m:
                shift *= self.cfg.max_point_lead_m / norm
            led.append(p + shift)
        return led

    @property
    def done(self) -> bool:
        """True once the policy has emitted its last segment."""
        return bool(self.policy.done)

    def next_chunk(self, obs):
        """Plan one segment from `obs` and return its targets [(pose7, opening_m), ...].

        Returns an empty list once the episode's last anchor has been reached.
        """
        if self.policy.done:
            return []
        from rev_core.policy import Observation
        observation = Observation(image=obs.rgb, tcp_pose=np.asarray(obs.tcp_pose, dtype=float),
                                  gripper=opening_to_binary(obs.gripper_m), depth=depth_frame(obs),
                                  state=getattr(obs, 'state', None))
        led = self._led_points(obs)
        if led is not None:
            self.policy.set_referring_points(led, new=False)
        try:
            segment = self.policy.step(observation)
        finally:
            if led is not None:  # the policy keeps the positions as seen (a reached point: where it was hit)
                self.policy.set_referring_points(self.referring_points, new=False)
        self.last_segment = segment
        chunk = [(pose.copy(), self._opening(g)) for pose, g in zip(segment.poses[1:], segment.gripper[1:])]
        chunk = self._scaled(segment, chunk, getattr(obs, 'q6', None))
        self._chunk_poses, self._follow = [p for p, _ in chunk], None
        self.reach_index = reach_index(segment, len(chunk))
        return chunk

    def live_target(self, m: int, pose7, t: float) -> np.ndarray:
        """Target m of the last chunk as streamed at time t (s, the clock of the times given with
        the points): moved to follow a moving point near its anchor (rev_ros.rollout.point_follow),
        else pose7 itself. (policy_node streams with its own copy of the weights, so the planner
        never makes them.)"""
        if not self.cfg.follow_moving_points or self.last_segment is None:
            return pose7
        if self._follow is None:
            self._follow = follow_weights(self.last_segment, self._chunk_poses)
        if m >= len(self._follow) or not self._follow[m]:
            return pose7
        return shifted(pose7, follow_offset(self._follow[m], self.track, t, self.cfg.point_lead_s,
                                            self.cfg.follow_max_offset_m))

    def _scaled(self, segment, chunk, q6):
        """Time-scale `chunk` when its segment ends or starts at a referring anchor."""
        ks = [k for k in getattr(segment, 'ks', []) if k is not None]
        ends, starts = segment.i + 1 in ks, segment.i in ks
        if not self.cfg.time_scale_referring or not chunk or not (ends or starts):
            return chunk
        from rev_ros.rollout.time_scaling import time_scale
        pinv, max_qd = self._joint_model(q6)
        scaled = time_scale(segment.poses[0], chunk, self.cfg.control_dt, self.cfg.referring_max_speed_mps,
                            pinv, max_qd, self.cfg.referring_dwell if ends else 0,
                            self.cfg.referring_max_stretch)
        self.added_steps = getattr(self, 'added_steps', 0) + len(scaled) - len(chunk)
        return scaled

    def warm_up(self) -> None:
        """Load now what the first time-scaled segment needs (the kinematics model and the time
        scaler): loaded there, it made that planning step about 150 ms slower than the others,
        and policy_node's target stream ran dry once in the first episode."""
        if self.cfg.time_scale_referring:
            import importlib
            from rev_ros.arm import robot
            importlib.import_module('rev_ros.rollout.time_scaling')
            self._joint_model(robot.HOME_Q)

    def _joint_model(self, q6):
        """(J^+ (6, 6), allowed joint speeds (6,)) at joints q6, or (None, None) without q6."""
        if q6 is None or not np.all(np.isfinite(q6)):
            return None, None
        if self._kin is None:
            from rev_ros.arm.kinematics import PiperKinematics
            from rev_ros.arm.motion import load_motion_limits
            self._kin = PiperKinematics()
            self._max_qd = self.cfg.joint_speed_fraction * np.asarray(load_motion_limits().max_velocity)
        return np.linalg.pinv(self._kin.jacobian(np.asarray(q6, dtype=float)), rcond=1e-3), self._max_qd

    def _opening(self, binary: float) -> float:
        return self.cfg.closed_opening_m if binary >= 0.5 else self.cfg.open_opening_m
