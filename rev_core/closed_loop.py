"""`ClosedLoopPolicy`: what a controller needs of ReV and of every baseline.

`rev_core.policy.RevPolicy` and the baselines of `rev_core.baselines` satisfy it structurally;
`rev_core.methods.load_method` returns one, and `rev_ros.rollout.policy_controller` drives one.
The controller also reads a few optional attributes with getattr where a policy has them:
`ks` and `n2` (slots and segment length, for leading moving points), `abort` (a callable
polled before every network call), `on_anchors` (called once the global head is done) and
`generator` (the sampler's torch.Generator, reseeded by the evaluation).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    from rev_core.policy import Observation, Segment


@runtime_checkable
class ClosedLoopPolicy(Protocol):
    """A policy stepped once per anchor from observations, steered by referring points."""

    @property
    def i(self) -> int:
        """Index of the anchor the next segment starts from."""

    @property
    def done(self) -> bool:
        """True once the episode's last segment has been emitted."""

    def reset(self, tcp_pose7, gripper) -> None:
        """Start an episode from the measured tcp pose (7,) and gripper state (0 open .. 1 closed)."""

    def set_referring_point(self, p3) -> None:
        """Steer through one point (3,), m in base_link; None clears."""

    def set_referring_points(self, points, new: bool | None = None) -> str:
        """Steer through points (M, 3) in order; `new` is the caller's own same-list decision
        (None: the policy decides). Returns 'new', 'retargeted', 'cleared' or 'ignored'."""

    def step(self, obs: Observation) -> Segment:
        """Plan and return the next segment from `obs`."""
