"""In-process rollout: SimWorld + ArmServo + a controller, no ROS (fast path for data and evaluation).

Timing of one control step (dt = task.dt, physics at sim.physics_hz, 8 physics steps per target at
30 Hz / 240 Hz)::

    target k issued at t_k = k * dt ──> servo.set_target(pose_k, t_k)
    │ physics step j = 0 .. 7:  cmd = servo.update(t); world.apply_command(cmd.q + gripper_k); step
    └─ t_{k+1}: next target of the chunk; an empty chunk ends the episode

The controller protocol (duck-typed)::

    controller.reset(obs)                    # once, after the world reset
    controller.next_chunk(obs) -> [(pose7, gripper_opening_m), ...]   # [] = done
    controller.live_target(m, pose7, t_s) -> pose7   # optional: target m of the chunk as issued at t_s
    controller.reach_index, controller.cfg.reach     # optional: target m of the chunk is issued again
                                                     # while the arm has not reached it (reach_hold)

`obs` is a SimObservation rendered fresh at the chunk boundary.
"""
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from rev_ros.rollout.episode_log import CameraModel, EpisodeLog
from sim_bridge.expert import ScriptedExpert
from sim_bridge.referring_points import episode_via_point


@dataclass
class SimObservation:
    """What a controller sees at a chunk boundary.

    Args:
        rgb: (H, W, 3) uint8 colour frame, or None when images are switched off.
        depth: (H, W) float32 depth in m, or None.
        tcp_pose: (7,) measured tcp pose in base_link.
        gripper_m: measured gripper opening, m.
        q: (6,) measured joints, rad.
        time_s: simulated time, s.
        camera: the CameraModel (intrinsics, base_T_camera) of rgb and depth, or None.
        state: (10,) the simulator's privileged state (`SimWorld.privileged_state`: object pose,
            goal), for the DIAGNOSTIC state encoder only, or None.
    """

    rgb: np.ndarray | None
    depth: np.ndarray | None
    tcp_pose: np.ndarray
    gripper_m: float
    q: np.ndarray
    time_s: float
    camera: CameraModel | None = None
    state: np.ndarray | None = None


@dataclass
class RolloutResult:
    """Outcome of one episode.

    Args:
        tcp_positions: (T,) x 3 measured tcp positions at the control rate (T = steps + 1:
            one sample as each target is issued, plus the final state), m.
        times: (T,) sample times, s.
        success: task_success and, with a referring point, min_distance_to_point <= the task's
            via_success_radius_m.
        task_success: the task's own success rule at the end of the episode.
        min_distance_to_point: smallest tcp distance to the referring point over every physics
            step, m, or None without a point.
        steps: control steps executed.
        log: EpisodeLog when record=True, else None.
        tcp_poses: (T, 7) measured tcp poses at the control rate.
        gripper: (T,) measured gripper opening at the control rate, m.
        targets: (steps, 7) tcp targets sent; target_gripper (steps,) openings sent, m.
        servo_status: {status: count} over the servo cycles.
        extra_min_distances: closest approach to each of run_episode's extra_points, m.
    """

    tcp_positions: np.ndarray
    times: np.ndarray
    success: bool
    task_success: bool
    min_distance_to_point: float | None
    steps: int
    log: EpisodeLog | None = None
    tcp_poses: np.ndarray = None
    gripper: np.ndarray = None
    targets: np.ndarray = None
    target_gripper: np.ndarray = None
    servo_status: dict = field(default_factory=dict)
    extra_min_distances: list = field(default_factory=list)


class ExpertController:
    """The scripted expert behind the controller protocol (it reads the world's ground truth).

    Args:
        world: the SimWorld being rolled out (its scene_state() feeds the expert).
        expert: a ScriptedExpert; defaults to one for world.task.
        chunk_steps: targets per chunk; None returns the whole N-step plan at once.
    """

    def __init__(self, world, expert: ScriptedExpert | None = None, chunk_steps: int | None = None):
        self.world = world
        self.expert = expert or ScriptedExpert(world.task)
        self.chunk_steps = chunk_steps
        self._plan = []

    def reset(self, obs) -> None:
        """Plan the whole demonstration from the freshly reset scene."""
        self._plan = list(self.expert.plan(self.world.scene_state()))

    def next_chunk(self, obs) -> list:
        """The next targets of the plan ([] when it is used up)."""
        n = len(self._plan) if self.chunk_steps is None else self.chunk_steps
        chunk, self._plan = self._plan[:n], self._plan[n:]
        return chunk


def camera_model(world) -> CameraModel:
    """CameraModel (intrinsics + base_T_camera) of the world's camera."""
    cam = world.camera
    return CameraModel(cam.width, cam.height, cam.k.copy(), cam.base_T_camera.copy(), cam.config.frame_id)


class _Recorder:
    """Collects joint states, commands and camera frames at their own rates."""

    def __init__(self, world, joint_every: int, camera_every: int):
        self.world, self.joint_every, self.camera_every = world, joint_every, camera_every
        self.jt, self.q, self.qd, self.g, self.ct, self.cmd = [], [], [], [], [], []
        self.it, self.rgb, self.depth = [], [], []
        self.tt, self.targets = [], []
        self.ot, self.objects = [], []

    def target(self, pose7) -> None:
        """Record a commanded tcp target at the current time (the action of a demonstration)."""
        self.tt.append(self.world.time_s)
        self.targets.append(np.array(pose7, dtype=float))

    def sample(self, cmd7, frame=None) -> None:
        """Record at the current physics step when its rate divides it."""
        w = self.world
        if w.steps % self.joint_every == 0:
            st = w.state()
            self.jt.append(st.time_s)
            self.q.append(st.q6)
            self.qd.append(st.qd6)
            self.g.append(st.gripper_m)
            self.ct.append(st.time_s)
            self.cmd.append(np.array(cmd7, dtype=float))
        if w.steps % self.camera_every == 0:
            rgb, depth = frame if frame is not None else w.render()
            self.it.append(w.time_s)
            self.rgb.append(rgb)
            self.depth.append(depth)
            self.ot.append(w.time_s)
            self.objects.append(w.object_pose())

    def log(self, metadata: dict) -> EpisodeLog:
        h, w = self.world.camera.height, self.world.camera.width
        return EpisodeLog(
            joint_times=np.array(self.jt), q=np.array(self.q).reshape(-1, 6), qd=np.array(self.qd).reshape(-1, 6),
            gripper=np.array(self.g), cmd_times=np.array(self.ct), cmd=np.array(self.cmd).reshape(-1, 7),
            image_times=np.array(self.it), rgb=np.array(self.rgb, dtype=np.uint8).reshape(-1, h, w, 3),
            depth=np.array(self.depth, dtype=np.float32).reshape(-1, h, w), camera=camera_model(self.world),
            metadata=metadata, target_times=np.array(self.tt), targets=np.array(self.targets).reshape(-1, 7),
            object_times=np.array(self.ot), object_poses=np.array(self.objects).reshape(-1, 7))


def observe(world, with_image: bool = True) -> SimObservation:
    """SimObservation of the world now (fresh camera frame when with_image)."""
    st = world.state()
    rgb, depth = world.render() if with_image else (None, None)
    return SimObservation(rgb, depth, st.tcp_pose7, st.gripper_m, st.q6, st.time_s,
                          camera_model(world) if with_image else None, world.privileged_state())


def run_episode(world, controller, servo, seed: int, *, max_steps: int | None = None, referring_point=None,
                record: bool = False, camera_rate_hz: float = 30.0, image_every_chunk: bool = True,
                on_chunk: Callable | None = None, joint_rate_hz: float = 120.0,
                extra_points=()) -> RolloutResult:
    """Reset `world` to `seed` and run `controller` through `servo` until it is done.

    Args:
        world: sim_bridge.world.SimWorld.
        controller: object with reset(obs) and next_chunk(obs) -> list of (pose7, gripper_m).
        servo: rev_ros.arm.servo.ArmServo whose rate_hz equals the physics rate.
        seed: layout seed.
        max_steps: control-step limit; defaults to world.task.max_steps. Targets a controller
            adds by slowing down near a referring point (its `added_steps`) extend the limit by
            as many steps: the limit is meant for the nominal plan, not for the slow-down.
        referring_point: (3,) point in base_link the tcp should pass (m); also handed to the
            controller's set_referring_point(p) when it has one. For a -via task without a
            point, the episode's via point (sim_bridge.referring_points.episode_via_point) is used.
        record: collect an EpisodeLog.
        camera_rate_hz: camera frame rate of the log, Hz.
        image_every_chunk: render a fresh frame for every observation; False gives rgb=None
            (fast runs of controllers that do not look, such as the expert).
        on_chunk: callback(chunk, obs) called with every chunk before it runs.
        joint_rate_hz: joint-state / command rate of the log, Hz.
        extra_points: (K, 3) more points whose closest tcp approach is tracked at every physics
            step like referring_point's (RolloutResult.extra_min_distances), but never told to
            the controller: one roll-out of a policy that does not see points scores several
            settings.

    Returns:
        RolloutResult.
    """
    task, hz = world.task, world.sim.physics_hz
    world.reset(seed)
    servo.reset(world.state().q6)
    substeps = max(1, int(round(task.dt * hz)))
    max_steps = task.max_steps if max_steps is None else int(max_steps)
    if referring_point is None and task.via:
        referring_point = episode_via_point(world, seed)
    point = None if referring_point is None else np.asarray(referring_point, dtype=float)
    rec = _Recorder(world, max(1, int(round(hz / joint_rate_hz))), max(1, int(round(hz / camera_rate_hz)))) \
        if record else None
    obs = observe(world, image_every_chunk or record)
    if rec:
        rec.sample(world.command, (obs.rgb, obs.depth))
    controller.reset(obs)
    if point is not None and hasattr(controller, 'set_referring_point'):
        controller.set_referring_point(point)
    track = _Track(world, point, extra_points)
    live = getattr(controller, 'live_target', None)  # a target as streamed now (a moving point followed)
    reach = getattr(getattr(controller, 'cfg', None), 'reach', None)  # a referring anchor waits for the arm
    steps, waited = 0, 0
    def limit():
        return max_steps + int(getattr(controller, 'added_steps', 0)) + waited

    while steps < limit():
        chunk = controller.next_chunk(obs)
        if not chunk:
            break
        if on_chunk is not None:
            on_chunk(chunk, obs)
        wait_at = getattr(controller, 'reach_index', None) if reach is not None else None
        for m, (pose7, opening) in enumerate(chunk):
            if steps >= limit():
                break
            start = world.time_s
            while True:  # once, or again while the arm has not reached a referring anchor (reach_hold)
                target = live(m, pose7, world.time_s) if live is not None else pose7
                track.target(target, opening)
                _hold_target(world, servo, target, opening, substeps, rec, track)
                steps += 1
                if m != wait_at or not reach.keeps(target[:3], world.tcp_position(), world.time_s - start):
                    break
                waited += 1
        obs = observe(world, image_every_chunk)
    return track.result(steps, rec, seed)


def _hold_target(world, servo, pose7, opening, substeps, rec, track) -> None:
    """Issue one target and run the physics steps of one control period."""
    pose7 = np.asarray(pose7, dtype=float)
    servo.set_target(pose7[:3], pose7[3:], world.time_s)
    if rec:
        rec.target(pose7)
    for _ in range(substeps):
        cmd = servo.update(world.time_s)
        track.status(cmd.status)
        applied = world.apply_command(np.append(cmd.q, opening), cmd.qd)
        world.step()
        track.physics_step()
        if rec:
            rec.sample(applied)


class _Track:
    """Control-rate samples, referring-point distance and servo statuses of one episode."""

    def __init__(self, world, point, extra_points=()):
        self.world, self.point = world, point
        self.extra = [np.asarray(p, dtype=float) for p in extra_points]
        self.poses, self.times, self.grip, self.targets, self.tgrip = [], [], [], [], []
        self.statuses = {}
        self.min_dist = np.inf
        self.extra_min = [np.inf] * len(self.extra)
        self._sample()

    def _sample(self):
        st = self.world.state()
        self.poses.append(st.tcp_pose7)
        self.times.append(st.time_s)
        self.grip.append(st.gripper_m)

    def target(self, pose7, opening):
        if len(self.targets):
            self._sample()
        self.targets.append(np.asarray(pose7, dtype=float))
        self.tgrip.append(float(opening))

    def status(self, s):
        self.statuses[s] = self.statuses.get(s, 0) + 1

    def physics_step(self):
        if self.point is None and not self.extra:
            return
        tcp = self.world.tcp_position()
        if self.point is not None:
            self.min_dist = min(self.min_dist, float(np.linalg.norm(tcp - self.point)))
        for j, p in enumerate(self.extra):
            self.extra_min[j] = min(self.extra_min[j], float(np.linalg.norm(tcp - p)))

    def result(self, steps, rec, seed) -> RolloutResult:
        if self.targets:
            self._sample()
        w = self.world
        task_ok = w.task_success()
        dist = None if self.point is None else float(self.min_dist)
        ok = task_ok and (dist is None or dist <= w.task.via_success_radius_m)
        log = None
        if rec:
            goal = w.goal_position()
            meta = {'task': w.task.name, 'seed': int(seed), 'success': bool(ok), 'task_success': bool(task_ok),
                    'referring_point': None if self.point is None else self.point.tolist(),
                    'min_distance_to_point': dist, 'dt': w.task.dt, 'N': w.task.N, 'N1': w.task.N1,
                    'N2': w.task.N2,
                    'goal_position': None if goal is None else goal.tolist()}
            log = rec.log(meta)
        poses = np.array(self.poses).reshape(-1, 7)
        return RolloutResult(poses[:, :3].copy(), np.array(self.times), bool(ok), bool(task_ok), dist, steps, log,
                             poses, np.array(self.grip), np.array(self.targets).reshape(-1, 7),
                             np.array(self.tgrip), dict(self.statuses), [float(d) for d in self.extra_min])
