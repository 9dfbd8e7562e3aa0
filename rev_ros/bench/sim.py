"""Simulation speed: 240 Hz physics + 30 Hz RGB-D camera (real-time factor, camera ms per frame).

Three figures, all single-threaded (PyBullet DIRECT + TinyRenderer):
  * physics_camera: joint position commands every step, a camera frame every 1/camera_hz s;
  * camera: ms per RGB-D frame at the configured size;
  * rollout: the in-process expert rollout (IK + Ruckig servo every physics step) with recording.
"""
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from rev_ros.rollout.inprocess import ExpertController, run_episode
from rev_ros.arm.kinematics import PiperKinematics
from rev_ros.arm.servo import ArmServo, ServoConfig
from sim_bridge.sim_config import SimConfig
from sim_bridge.tasks import load_task
from sim_bridge.world import SimWorld


def add_arguments(parser) -> None:
    """Options of `rev bench sim`."""
    parser.add_argument('--task', default='pick_place', help='task scene to simulate')
    parser.add_argument('--seconds', type=float, default=10.0, help='simulated seconds for physics_camera')
    parser.add_argument('--camera-hz', type=float, default=30.0, help='camera frame rate, Hz')
    parser.add_argument('--width', type=int, default=128, help='image width, px')
    parser.add_argument('--height', type=int, default=128, help='image height, px')
    parser.add_argument('--frames', type=int, default=100, help='frames timed for the camera figure')


def _world(args) -> SimWorld:
    sim = SimConfig()
    camera = dataclasses.replace(sim.camera, width=args.width, height=args.height)
    return SimWorld(load_task(args.task), sim=dataclasses.replace(sim, camera=camera))


def physics_camera(world, seconds: float, camera_hz: float) -> dict:
    """Real-time factor of physics + commands + camera at camera_hz."""
    hz = world.sim.physics_hz
    steps, every = int(seconds * hz), max(1, int(round(hz / camera_hz)))
    home = np.array(world.sim.home_q)
    world.reset(0)
    t0 = time.perf_counter()
    for k in range(steps):
        q = home + 0.3 * np.sin(2 * np.pi * 0.25 * k / hz) * np.array([1.0, 0.3, -0.3, 0.5, 0.3, 1.0])
        world.apply_command(np.append(q, 0.08))
        world.step()
        if k % every == 0:
            world.render()
    wall = time.perf_counter() - t0
    return {'sim_s': steps / hz, 'wall_s': wall, 'real_time_factor': steps / hz / wall,
            'physics_hz': hz, 'camera_hz': camera_hz}


def camera(world, frames: int) -> dict:
    """ms per RGB-D frame (render + z-buffer to metres)."""
    world.render()
    t0 = time.perf_counter()
    for _ in range(frames):
        world.render()
    ms = 1000 * (time.perf_counter() - t0) / frames
    return {'ms_per_frame': ms, 'width': world.camera.width, 'height': world.camera.height}


def rollout(world) -> dict:
    """Real-time factor of the recorded in-process expert rollout (servo every physics step)."""
    servo = ArmServo(ServoConfig(rate_hz=world.sim.physics_hz), PiperKinematics())
    out = {}
    for record in (False, True):
        t0 = time.perf_counter()
        r = run_episode(world, ExpertController(world), servo, 0, record=record, image_every_chunk=record)
        wall = time.perf_counter() - t0
        sim_s = r.steps * world.task.dt
        key = 'recorded' if record else 'plain'
        out[key] = {'sim_s': sim_s, 'wall_s': wall, 'real_time_factor': sim_s / wall, 'success': r.success}
    return out


def run(args) -> int:
    """Print the figures and write them to args.out as JSON."""
    world = _world(args)
    figures = {'task': args.task, 'physics_camera': physics_camera(world, args.seconds, args.camera_hz),
               'camera': camera(world, args.frames), 'rollout': rollout(world),
               'machine': 'single thread (PyBullet DIRECT, ER_TINY_RENDERER)'}
    world.close()
    print(json.dumps(figures, indent=2))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=2))
    return 0
