"""PolicyController: the ReV policy as a controller of the in-process rollout and of policy_node.

It is the one adapter between `rev_core.policy.RevPolicy` (anchors and fine segments in the
policy's action space) and the robot (tcp targets + gripper opening in m), so the evaluation
harness and the ROS node run exactly the same code.

Timing (one anchor step i, dt = 1/30 s, N2 fine poses per segment):

    anchor i                          anchor i+1
      |--- pose 1 --- pose 2 --- ... --- pose N2-1 ---|
      ^ step(obs_i) plans here             ^ step(obs_{i+1}) plans here (the node starts it
        (pose 0 == anchor i is not           `lookahead` targets early so streaming never stalls)
         streamed again)
"""
from dataclasses import dataclass

import numpy as np

from rev_ros.arm import robot


@dataclass
class ControllerConfig:
    """Args:
        open_opening_m: gripper opening commanded for the binary action 0 (open).
        closed_opening_m: gripper opening commanded for the binary action 1 (closed).
    """

    open_opening_m: float = robot.GRIPPER_MAX_M
    closed_opening_m: float = 0.0


def opening_to_binary(opening_m: float) -> float:
    """Gripper opening (m) -> binary action (1 closed, 0 open), threshold at half range."""
    return 1.0 if opening_m < 0.5 * robot.GRIPPER_MAX_M else 0.0


class PolicyController:
    """Drive a RevPolicy chunk by chunk from robot observations.

    Args:
        policy: a rev_core.policy.RevPolicy.
        cfg: gripper mapping.
    """

    def __init__(self, policy, cfg: ControllerConfig = ControllerConfig()):
        self.policy = policy
        self.cfg = cfg
        self.last_segment = None
        self.referring_point = None

    def reset(self, obs) -> None:
        """Start an episode from the observed tcp pose (SimObservation-like: tcp_pose, gripper_m)."""
        self.policy.reset(np.asarray(obs.tcp_pose, dtype=float), opening_to_binary(obs.gripper_m))
        self.last_segment = None
        if self.referring_point is not None:
            self.policy.set_referring_point(self.referring_point)

    def set_referring_point(self, point) -> None:
        """Steer through `point` (3,) in base_link (m), or clear it with None."""
        self.referring_point = None if point is None else np.asarray(point, dtype=float)
        self.policy.set_referring_point(self.referring_point)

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
                                  gripper=opening_to_binary(obs.gripper_m))
        segment = self.policy.step(observation)
        self.last_segment = segment
        return [(pose.copy(), self._opening(g)) for pose, g in zip(segment.poses[1:], segment.gripper[1:])]

    def _opening(self, binary: float) -> float:
        return self.cfg.closed_opening_m if binary >= 0.5 else self.cfg.open_opening_m
