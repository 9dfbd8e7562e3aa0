"""What policy_node plans with, built the same way in its planner process and its planner thread.

`PolicySpec` names the checkpoint and the inference settings; `build_controller(spec)` loads
the policy (`rev_core.policy.RevPolicy`, or a baseline of `rev_core.methods.load_method`),
refuses a diagnostic checkpoint, traces the networks (`warm_up`) and wraps it in the
PolicyController that the in-process rollout uses too. No ROS here: the planner process
imports this module without rclpy.
"""
from dataclasses import dataclass, field

from rev_ros.rollout.policy_controller import ControllerConfig, PolicyController


@dataclass
class PolicySpec:
    """Args:
        checkpoint: checkpoint directory.
        method: 'rev' or a baseline name of rev_core.methods.METHOD_NAMES.
        device: torch device.
        ddim_steps: DDIM steps (None: the checkpoint's).
        tpp_every: re-run TPP every n steps (None: once per point).
        interpolator: 'ldh' or a baseline interpolator.
        gripper_guard: RevPolicy.gripper_guard ('checkpoint', (before, after) or None).
        retarget_m: RevPolicy.retarget_m, m.
        controller: the PolicyController's config.
        warm_up: trace the networks before the first request.
        priority: SCHED_FIFO priority of the thread that plans, once loaded (PlannerProcess's
            child only; 0: the normal scheduler).
        priority_scope: when that priority (and `nice`) holds: 'all' (every request) or
            'reaction' (a request with new points, until its anchors are out; the normal
            scheduler at nice 0 else).
        nice: CFS nice (-20..0) of the thread that plans, in the same scope (PlannerProcess's
            child only; 0: left alone).
    """

    checkpoint: str
    method: str = 'rev'
    device: str = 'cpu'
    ddim_steps: int | None = None
    tpp_every: int | None = None
    interpolator: str = 'ldh'
    gripper_guard: object = 'checkpoint'
    retarget_m: float = 0.05
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    warm_up: bool = True
    priority: int = 0
    priority_scope: str = 'reaction'
    nice: int = 0


@dataclass
class PlannerInfo:
    """What the node needs to know of the policy it plans with (no torch on the node's side).

    Args:
        encoder_type: 'rgb' or 'points' (the node subscribes depth for 'points').
        ddim_steps: the policy's DDIM steps as loaded.
        early_anchors: the policy reports its anchors as soon as its global head is done.
        warm_up_s: seconds the tracing took (0: none).
        warm_up_error: why the warm-up failed ('' when it did not).
    """

    encoder_type: str = 'rgb'
    ddim_steps: int | None = None
    early_anchors: bool = False
    warm_up_s: float = 0.0
    warm_up_error: str = ''


def load_policy(spec: PolicySpec):
    """The closed-loop policy of `spec` (CheckpointError for an unusable or diagnostic checkpoint)."""
    from rev_core.checkpoint import CheckpointError
    if spec.method != 'rev':
        from rev_core.methods import load_method
        policy = load_method(spec.checkpoint, spec.method, ddim_steps=spec.ddim_steps)
    else:
        from rev_core.policy import RevPolicy
        policy = RevPolicy.from_checkpoint(spec.checkpoint, device=spec.device, ddim_steps=spec.ddim_steps,
                                           tpp_every=spec.tpp_every, interpolator=spec.interpolator,
                                           gripper_guard=spec.gripper_guard)
    if policy.cfg.encoder.type == 'state':
        raise CheckpointError(f'checkpoint {spec.checkpoint} is a DIAGNOSTIC (encoder.type: state, the '
                              'simulator\'s object pose): it runs in `rev eval` only, never on a robot')
    return policy


def describe(policy) -> PlannerInfo:
    """The PlannerInfo of a loaded policy (before its warm-up)."""
    encoder = getattr(getattr(policy, 'cfg', None), 'encoder', None)
    return PlannerInfo(encoder_type=getattr(encoder, 'type', 'rgb'), ddim_steps=getattr(policy, 'ddim_steps', None),
                       early_anchors=hasattr(policy, 'on_anchors'))


def warm_up(policy, info: PlannerInfo) -> None:
    """Trace the policy's networks now (RevPolicy.warm_up, about 1 s), noting the time or the failure."""
    run = getattr(policy, 'warm_up', None)
    if run is None:
        return
    try:
        info.warm_up_s = float(run() or 0.0)
    except Exception as err:  # noqa: BLE001 - the first step traces instead
        info.warm_up_error = repr(err)


def build_controller(spec: PolicySpec, policy=None) -> tuple:
    """(PolicyController, PlannerInfo) for `spec` (`policy`: an already loaded one)."""
    policy = policy if policy is not None else load_policy(spec)
    policy.retarget_m = spec.retarget_m
    info = describe(policy)
    controller = PolicyController(policy, spec.controller)
    if spec.warm_up:
        warm_up(policy, info)
        controller.warm_up()
    return controller, info
