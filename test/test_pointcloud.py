"""rev_core.pointcloud: depth + intrinsics + base_T_camera -> a fixed-size cloud in base_link."""
import numpy as np
import pytest

from rev_core.pointcloud import (CloudSettings, DepthFrame, cloud_from_frame, deproject,
                                 farthest_point_sample)

SIZE, F, HEIGHT = 64, 80.0, 1.0  # overhead camera: 64x64 px, focal 80 px, 1 m above the table


def overhead_camera():
    """K and base_T_camera of a camera 1 m above (0.3, 0, 0) looking straight down."""
    k = np.array([[F, 0, (SIZE - 1) / 2], [0, F, (SIZE - 1) / 2], [0, 0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # optical z points down (-z of base_link)
    T[:3, 3] = [0.3, 0.0, HEIGHT]
    return k, T


def block_scene(top_z=0.05, rows=slice(28, 36), cols=slice(28, 36)):
    """Depth of the table (z = 0) with a block whose top is at top_z over the given pixels."""
    depth = np.full((SIZE, SIZE), HEIGHT, np.float32)
    depth[rows, cols] = HEIGHT - top_z
    k, T = overhead_camera()
    return DepthFrame(depth, k, T)


def test_deproject_inverts_the_pinhole_projection():
    k, T = overhead_camera()
    frame = block_scene()
    pts = deproject(frame.depth, k, T).reshape(SIZE, SIZE, 3)
    np.testing.assert_allclose(pts[0, 0, 2], 0.0, atol=1e-9)  # table pixel lands on the table
    np.testing.assert_allclose(pts[30, 30, 2], 0.05, atol=1e-6)  # block top
    cam = np.linalg.inv(T) @ np.append(pts[10, 50], 1.0)
    uv = k @ cam[:3] / cam[2]
    np.testing.assert_allclose(uv[:2], [50, 10], atol=1e-9)


def test_table_removed_block_kept_and_count_fixed():
    s = CloudSettings(num_points=32, crop_min=(0.0, -0.4, 0.0), crop_max=(0.6, 0.4, 0.4))
    cloud = cloud_from_frame(block_scene(), s)
    assert cloud.shape == (32, 3) and cloud.dtype == np.float32
    np.testing.assert_allclose(cloud[:, 2], 0.05, atol=1e-6)  # only the block top survives
    centre = deproject(block_scene().depth, *overhead_camera()).reshape(SIZE, SIZE, 3)[31:33, 31:33].mean((0, 1))
    assert np.max(np.linalg.norm(cloud[:, :2] - centre[:2], axis=1)) < 0.06


@pytest.mark.parametrize('sampling', ['voxel', 'fps'])
def test_sampling_is_deterministic_and_exact(sampling):
    s = CloudSettings(num_points=20, sampling=sampling, voxel_m=0.001)
    frame = block_scene()
    a, b = cloud_from_frame(frame, s), cloud_from_frame(frame, s)
    np.testing.assert_array_equal(a, b)
    assert len(np.unique(a, axis=0)) == 20  # 64 block pixels, 20 distinct points drawn


def test_fewer_points_than_m_are_repeated_and_empty_crop_gives_the_box_centre():
    s = CloudSettings(num_points=100, voxel_m=0.001)
    cloud = cloud_from_frame(block_scene(), s)
    assert cloud.shape == (100, 3) and len(np.unique(cloud, axis=0)) == 64
    outside = CloudSettings(num_points=8, crop_min=(0.5, 0.3, 0.0), crop_max=(0.6, 0.4, 0.4))
    empty = cloud_from_frame(block_scene(), outside)
    np.testing.assert_allclose(empty, np.tile([0.55, 0.35, 0.2], (8, 1)), atol=1e-6)


def test_crop_box_and_invalid_depth():
    frame = block_scene()
    frame.depth[30, 30] = np.nan
    frame.depth[31, 31] = 0.0
    s = CloudSettings(num_points=64, voxel_m=0.001, crop_min=(0.0, -0.4, 0.0), crop_max=(0.6, 0.4, 0.04))
    empty = cloud_from_frame(frame, s)  # the block top (0.05 m) is above the box
    assert np.all(np.isfinite(empty))
    s.crop_max = (0.6, 0.4, 0.4)
    cloud = cloud_from_frame(frame, s)
    assert len(np.unique(cloud, axis=0)) == 62  # 64 block pixels minus the two without depth


def test_colour_per_point():
    frame = block_scene()
    rgb = np.zeros((SIZE, SIZE, 3), np.uint8)
    rgb[28:36, 28:36] = [255, 0, 51]
    s = CloudSettings(num_points=16, use_color=True)
    cloud = cloud_from_frame(frame, s, rgb)
    assert cloud.shape == (16, 6)
    np.testing.assert_allclose(cloud[:, 3:], np.tile([1.0, 0.0, 0.2], (16, 1)), atol=1e-6)
    with pytest.raises(ValueError, match='colour'):
        cloud_from_frame(frame, s)
    with pytest.raises(ValueError, match='aligned'):  # colour of another size than the depth image
        cloud_from_frame(frame, s, np.zeros((SIZE, SIZE + 16, 3), np.uint8))


def test_farthest_point_sampling_spreads_out():
    line = np.stack([np.linspace(0, 1, 101), np.zeros(101), np.zeros(101)], axis=1)
    idx = farthest_point_sample(line, 3, start=0)
    assert list(idx) == [0, 100, 50]


def test_sim_camera_cloud_sees_the_cube():
    from sim_bridge.tasks import load_task
    from sim_bridge.world import SimWorld
    world = SimWorld(load_task('pick_place'))
    try:
        world.reset(3)
        rgb, depth = world.render()
        cam = world.camera
        pixels = deproject(depth, cam.k, cam.base_T_camera).reshape(cam.height, cam.width, 3)
        v, u = 70, 40
        np.testing.assert_allclose(pixels[v, u], cam.deproject(u, v, depth[v, u]), atol=1e-9)
        s = CloudSettings()
        cloud = cloud_from_frame(DepthFrame(depth, cam.k, cam.base_T_camera), s, rgb)
        cube = world.object_position()
    finally:
        world.close()
    assert cloud.shape == (512, 3)
    assert np.all(cloud[:, 2] > s.table_margin_m)
    assert np.all((cloud >= np.array(s.crop_min) - 1e-6) & (cloud <= np.array(s.crop_max) + 1e-6))
    assert np.sum(np.linalg.norm(cloud - cube, axis=1) < 0.035) >= 10  # the 4 cm cube is in the cloud
