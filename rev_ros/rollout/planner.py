"""`Planner`: what policy_node needs of whatever plans for it.

`rev_ros.rollout.planner_thread.PlannerThread` (the policy on a worker thread) and
`rev_ros.rollout.planner_process.PlannerProcess` (the policy in a child process) satisfy it
structurally; the request kinds are described in planner_thread's docstring.
"""
from typing import Protocol, runtime_checkable

from rev_ros.rollout.planner_thread import PlanResult


@runtime_checkable
class Planner(Protocol):
    """Plans one request at a time off the caller's thread; results are polled."""

    @property
    def busy(self) -> bool:
        """True from a submit until its result has been polled."""

    @property
    def done(self) -> bool:
        """True once the policy has emitted its episode's last segment."""

    @property
    def generation(self) -> int:
        """Counts invalidate() calls; results of older generations are dropped."""

    @property
    def epoch(self) -> int:
        """Counts restarts of the policy (its state was lost: the episode must restart)."""

    @property
    def info(self):
        """The policy's PlannerInfo (rev_ros.rollout.policy_loading)."""

    def submit(self, obs, kind: str = 'step', points=None, seq=None, new=None, t=None) -> None:
        """Ask for a plan from `obs`: kind 'step', 'splice' (after target `seq`) or 'reset'."""

    def preempt(self) -> bool:
        """Give up the running request if it is a 'step' (True if one was asked to stop)."""

    def configure(self, **attrs) -> None:
        """Set policy attributes before the next request runs."""

    def configure_controller(self, cfg) -> None:
        """Give the controller a new ControllerConfig before the next request runs."""

    def invalidate(self) -> None:
        """Results of requests submitted before now are dropped."""

    def poll(self) -> PlanResult | None:
        """The result of a finished current-generation request, else None (errors re-raised)."""

    def stop(self, timeout: float = 5.0) -> None:
        """End the planning (waits for a step in progress, at most `timeout` s)."""
