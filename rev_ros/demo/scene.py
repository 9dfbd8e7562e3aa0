"""The demo's scene: its referring point and the unsteered tcp path it is measured against.

The unsteered path comes from the in-process roll-out (`rev_ros.rollout.inprocess.run_episode`)
of the PolicyController that policy_node builds from its default parameters, on the same seed
and with no point: what the policy does when nobody steers it. The default point is the
evaluation's `detour` point of the seed (`rev eval` setting `detour`: drawn off the scripted
expert's path); the demo checks that the unsteered policy path misses it by >= 8 cm as well,
and otherwise draws a detour point against the unsteered path itself (and says so), so that
the steered pass is never one the policy would have made anyway.
"""
from dataclasses import dataclass, replace

import numpy as np

from sim_bridge.referring_points import DETOUR_MIN_MISS_M, detour_point, path_distance

UNSTEERED_SOURCE = 'in-process roll-out of the same PolicyController, no point'


@dataclass
class DemoScene:
    """The point of the demo and the unsteered episode of the same seed.

    Args:
        point: (3,) referring point in base_link, m (None: --no-point).
        kind: 'detour' or 'via'.
        object_position: (3,) initial object centre, m.
        unsteered: (T, 3) tcp path of the unsteered roll-out, m (None: --no-point).
        unsteered_task_success: the task's success rule at the end of that roll-out.
        unsteered_miss_m: distance from the point to the unsteered path (polyline), m.
        note: how the point was chosen, when it is not the evaluation's point of the seed.
    """

    point: np.ndarray | None
    kind: str
    object_position: np.ndarray
    unsteered: np.ndarray | None = None
    unsteered_task_success: bool | None = None
    unsteered_miss_m: float | None = None
    note: str = ''


def _policy_controller(checkpoint):
    """The PolicyController of policy_node with its default parameters (PolicyNodeConfig())."""
    from rev_ros.nodes.policy_config import PolicyNodeConfig, controller_config, gripper_guard_of
    from rev_ros.rollout.policy_loading import PolicySpec, build_controller
    cfg = PolicyNodeConfig()
    spec = PolicySpec(str(checkpoint), method=cfg.method, device=cfg.device, ddim_steps=cfg.ddim_steps or None,
                      tpp_every=cfg.tpp_every or None, interpolator=cfg.interpolator,
                      gripper_guard=gripper_guard_of(cfg), retarget_m=cfg.retarget_m,
                      controller=controller_config(cfg))
    return build_controller(spec)[0]


def unsteered_rollout(world, checkpoint, seed: int):
    """RolloutResult of the policy on `seed` with no referring point (the sampler seeded by `seed`)."""
    from rev_ros.arm.kinematics import PiperKinematics
    from rev_ros.arm.servo import ArmServo, ServoConfig
    from rev_ros.rollout.inprocess import run_episode
    controller = _policy_controller(checkpoint)
    generator = getattr(controller.policy, 'generator', None)
    if generator is not None:
        generator.manual_seed(int(seed))
    controller.set_referring_points([])
    servo = ArmServo(ServoConfig(rate_hz=world.sim.physics_hz), PiperKinematics())
    return run_episode(world, controller, servo, seed)


def make_scene(task_name: str, seed: int, checkpoint, kind: str = 'detour', log=print) -> DemoScene:
    """The DemoScene of (task, seed): the point of `kind` and the unsteered path.

    Raises:
        RuntimeError when no detour point that the unsteered path misses by >= 8 cm is found.
    """
    from rev_ros.evaluation.settings import SceneSettings
    from sim_bridge.referring_points import episode_via_point
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    task = load_task(task_name)
    world = SimWorld(task)
    try:
        world.reset(seed)
        object_position = world.object_position().copy()
        if kind == 'via':
            point = np.asarray(episode_via_point(world, seed), dtype=float)
        else:
            settings = SceneSettings(task)
            point = np.asarray(settings.setting('detour', world, seed).point, dtype=float)
        unsteered = unsteered_rollout(world, checkpoint, seed)
        path = np.asarray(unsteered.tcp_positions, dtype=float)
        miss, note = path_distance(path, point), ''
        if kind == 'detour' and miss < DETOUR_MIN_MISS_M:
            note = (f'the evaluation\'s detour point {np.round(point, 3).tolist()} of seed {seed} lies only '
                    f'{100 * miss:.1f} cm from the unsteered policy path; drew a detour point against that path')
            log(f'[rev demo] {note}', flush=True)
            world.reset(seed)
            facts = replace(settings.facts(world, seed), expert_path=lambda: path)
            point = np.asarray(detour_point(facts), dtype=float)
            miss = path_distance(path, point)
        if kind == 'detour' and miss < DETOUR_MIN_MISS_M:
            raise RuntimeError(f'the unsteered path passes {100 * miss:.1f} cm from the detour point of seed '
                               f'{seed} (needs >= {100 * DETOUR_MIN_MISS_M:.0f} cm): try another --seed')
        return DemoScene(point, kind, object_position, path, bool(unsteered.task_success), float(miss), note)
    finally:
        world.close()
