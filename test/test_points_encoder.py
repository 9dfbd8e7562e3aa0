"""encoder.type: points (DP3-style cloud encoder) end to end, and 'rgb' checkpoints unchanged."""
import dataclasses
import json

import numpy as np
import pytest
import torch

from rev_core.config import EncoderConfig
from rev_core.dataset import Demonstration, TrainingSet, nearest_image
from rev_core.encoder import OBS_POINTS, SEG_POINTS, make_encoder
from rev_core.pointcloud import CloudSettings, DepthFrame, cloud_from_frame
from rev_core.policy import Observation, RevPolicy
from rev_core.synthetic import make_demos, tiny_config
from rev_core.train import train
from rev_core.trajectory import anchor_indices, resampled_times

SIZE, F = 48, 60.0


def overhead_camera():
    """A camera 1 m above (0.35, 0, 0) looking straight down (K, base_T_camera)."""
    k = np.array([[F, 0, (SIZE - 1) / 2], [0, F, (SIZE - 1) / 2], [0, 0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [0.35, 0.0, 1.0]
    return k, T


def block_depth(xy) -> np.ndarray:
    """(SIZE, SIZE) depth of the table with a 5 cm block at xy (m, base_link)."""
    k, T = overhead_camera()
    u = int(round(k[0, 2] + F * (xy[0] - T[0, 3])))
    v = int(round(k[1, 2] - F * (xy[1] - T[1, 3])))
    depth = np.ones((SIZE, SIZE), np.float32)
    depth[max(v - 2, 0):v + 2, max(u - 2, 0):u + 2] = 0.95
    return depth


def with_depth(demo: Demonstration) -> Demonstration:
    """The demo with a depth stream that shows a block at its goal."""
    k, T = overhead_camera()
    depth = np.stack([block_depth(demo.tcp[-1, :2])] * len(demo.image_times))
    return dataclasses.replace(demo, depth=depth, camera_k=k, base_T_camera=T)


def points_config(steps=60):
    cfg = tiny_config(n1=8, n2=5, steps=steps)
    cfg.encoder = EncoderConfig(type='points', proprio_hidden=32, feature_dim=64, num_points=64,
                                point_widths=[16, 32], point_feature=32, point_jitter_m=0.001,
                                voxel_m=0.002, crop_min=[0.0, -0.4, 0.0], crop_max=[0.7, 0.4, 0.4])
    return cfg


def test_dp3_default_widths_have_about_60k_parameters_and_ignore_point_order():
    enc = make_encoder(EncoderConfig(type='points'))
    backbone = sum(p.numel() for n, p in enc.named_parameters() if n.startswith(('point_mlp', 'project')))
    assert 55_000 <= backbone <= 65_000
    torch.manual_seed(0)
    cloud, proprio = torch.rand(2, 512, 3), torch.rand(2, 8)
    out = enc(cloud, proprio)
    assert out.shape == (2, 128)
    torch.testing.assert_close(enc(cloud[:, torch.randperm(512)], proprio), out)
    assert not torch.allclose(enc(cloud + 0.05, proprio), out)  # it does look at the points


def test_training_set_clouds_are_the_policy_function_of_the_anchor_frames():
    cfg = points_config()
    demos = [with_depth(d) for d in make_demos(2, image_size=SIZE, steps=40)]
    data = TrainingSet(demos, cfg)
    s, n = CloudSettings.from_encoder(cfg.encoder), cfg.trajectory
    d = demos[1]
    frames = nearest_image(d.image_times, resampled_times(d.times, n.n)[anchor_indices(n.n1, n.n2)])
    for j, frame in enumerate(frames):
        expected = cloud_from_frame(d.depth_frame(frame), s, d.images[frame])
        np.testing.assert_array_equal(data.images[data.anchor_image[1, j]].numpy(), expected)
    batch = data.sample_batch(np.random.default_rng(0), 4)
    assert batch[OBS_POINTS].shape == (4, 64, 3) and batch[SEG_POINTS].shape == (4, 64, 3)


def test_demonstration_needs_depth_for_points():
    demo = make_demos(1, image_size=SIZE, steps=40)[0]
    with pytest.raises(ValueError, match='depth'):
        TrainingSet([demo], points_config())


@pytest.fixture(scope='module')
def points_checkpoint(tmp_path_factory):
    out = tmp_path_factory.mktemp('points_ckpt')
    demos = [with_depth(d) for d in make_demos(6, image_size=SIZE, steps=60)]
    summary = train(demos, points_config(steps=60), out, progress=False)
    return out, demos, summary


@pytest.mark.slow
def test_points_checkpoint_trains_loads_and_steps_on_depth(points_checkpoint):
    out, demos, summary = points_checkpoint
    assert summary['last']['loss'] < summary['first']['loss']
    assert json.loads((out / 'config.json').read_text())['encoder']['type'] == 'points'
    pol = RevPolicy.from_checkpoint(out)
    d = demos[0]
    k, T = overhead_camera()
    pol.reset(d.tcp[0], d.gripper[0])
    obs = Observation(d.images[0], d.tcp[0], 0.0, depth=DepthFrame(d.depth[0], k, T))
    seg = pol.step(obs)
    assert seg.poses.shape == (5, 7) and np.all(np.isfinite(seg.poses))
    with pytest.raises(ValueError, match='depth'):
        pol.step(Observation(d.images[0], seg.poses[-1], 0.0))


def test_bundled_rgb_checkpoints_still_load_and_step():
    from rev_ros.paths import checkpoint_path
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    from rev_core.methods import checkpoint_method, load_method
    bundled = sorted(p.parent for p in checkpoint_path().glob('*/config.json'))
    assert bundled
    for ckpt in bundled:  # the ReV checkpoints and the <task>_dp_concat baselines
        pol = load_method(ckpt, checkpoint_method(ckpt))
        assert pol.cfg.encoder.type == 'rgb'
        task = json.loads((ckpt / 'train_info.json').read_text())['runs'][-1]['task']  # pick_place_teleop too
        world = SimWorld(load_task(task))
        try:
            world.reset(10000)
            rgb, _ = world.render()
            tcp = world.tcp_pose()
        finally:
            world.close()
        pol.reset(tcp, 0.0)
        seg = pol.step(Observation(rgb, tcp, 0.0))
        assert seg.poses.shape == (pol.n2, 7) and np.all(np.isfinite(seg.poses))


def test_bench_policy_times_a_fresh_points_model(tmp_path):
    """`rev bench policy --config` with encoder.type points (no checkpoint) builds its cloud from
    the rendered depth frame every step; the synthetic arcs only give it action statistics."""
    import json
    import subprocess
    import sys
    import yaml
    from rev_ros.paths import config_path
    cfg = yaml.safe_load(config_path('models', 'rev.yaml').read_text())
    cfg['encoder'].update(type='points', num_points=64, point_widths=[16, 32], point_feature=16)
    (tmp_path / 'points.yaml').write_text(yaml.safe_dump(cfg))
    out = tmp_path / 'policy.json'
    proc = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', 'bench', 'policy', '--config',
                           str(tmp_path / 'points.yaml'), '--steps', '3', '--train-steps', '0', '--no-eager',
                           '--reaction-points', '2', '--out', str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    figures = json.loads(out.read_text())
    assert figures['latency']['step']['n'] == 3 and figures['latency']['stages_median_ms']['encode_ms'] > 0
    reaction = figures['reaction']  # the guard's two GDH samples batched and one after the other
    assert reaction['batched']['n'] == reaction['sequential']['n'] == 2 and reaction['gripper_guard'] == [4, 3]
    assert 0 < reaction['batched']['median_ms'] and 0 < reaction['sequential']['median_ms']


def test_bench_policy_times_what_the_points_path_adds(tmp_path):
    """`rev bench policy --points-overrides` times the policy and a fresh model of its config
    with the override merged (encoder.type points) in alternating rounds of one process, and
    reports the paired difference of their step medians (issue 10's +3 ms figure)."""
    import json
    import subprocess
    import sys
    import yaml
    (tmp_path / 'points.yaml').write_text(yaml.safe_dump(
        {'encoder': {'type': 'points', 'num_points': 64, 'point_widths': [16, 32], 'point_feature': 16}}))
    out = tmp_path / 'policy.json'
    proc = subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', 'bench', 'policy', '--steps', '4',
                           '--rounds', '2', '--train-steps', '0', '--no-eager', '--reaction-points', '0',
                           '--points-overrides', str(tmp_path / 'points.yaml'), '--out', str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    o = json.loads(out.read_text())['points_overhead']
    assert o['encoder'] == {'policy': 'rgb', 'points': 'points'} and o['rounds'] == 2 and o['steps_per_round'] == 2
    assert len(o['added_ms_per_round']) == 2
    assert o['added_ms'] == pytest.approx(float(np.median(o['added_ms_per_round'])))
    assert o['points']['stages_median_ms']['encode_ms'] > 0
