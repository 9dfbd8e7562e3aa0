"""sim_bridge.render_process: a child process with a mirror of the world renders the same frame
as the world itself, follows a reset to another layout, and is restarted after it died."""
import dataclasses

import numpy as np
import pytest

from sim_bridge.render_process import RenderProcess
from sim_bridge.sim_config import load_sim_config
from sim_bridge.tasks import load_task
from sim_bridge.world import SimWorld


@pytest.fixture
def world():
    sim = load_sim_config()
    sim = dataclasses.replace(sim, camera=dataclasses.replace(sim.camera, width=80, height=60))
    w = SimWorld(load_task('pick_place'), sim=sim)
    w.reset(3)
    yield w
    w.close()


def _frame(renderer, world):
    renderer.request(world)
    return renderer.result()


def test_the_mirror_renders_what_the_world_shows(world):
    renderer = RenderProcess(world.sim)
    renderer.start(world.task, world.seed)
    try:
        world.apply_command(np.append(world.sim.home_q + np.array([0.4, 0.2, -0.1, 0.3, 0.0, 0.5]), 0.03))
        world.step(240)  # the arm and the fingers moved
        world.place_object([0.3, 0.1, 0.1])
        for want, got in zip(world.render(), _frame(renderer, world)):
            assert want.shape == got.shape and want.dtype == got.dtype
            np.testing.assert_array_equal(got, want)
        world.reset(7)  # another layout: the mirror rebuilds it
        for want, got in zip(world.render(), _frame(renderer, world)):
            np.testing.assert_array_equal(got, want)
        renderer._proc.kill()
        renderer._proc.wait()
        with pytest.raises(RuntimeError, match='render process'):
            _frame(renderer, world)
        assert not renderer.running
        renderer.start(world.task, world.seed)
        np.testing.assert_array_equal(_frame(renderer, world)[0], world.render()[0])
    finally:
        renderer.close()
