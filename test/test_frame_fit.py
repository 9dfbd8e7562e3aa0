"""rev_core.frame_fit: square frames as before, other sizes centre-cropped, K and depth moved along."""
import numpy as np
import torch

from rev_core.encoder import resize_images
from rev_core.frame_fit import centre_square, fit_depth, fit_images, fit_intrinsics

RNG = np.random.default_rng(0)
# a 640x480 camera with the sim camera's vertical field of view (fy = 0.5 H / tan(28 deg))
K640 = np.array([[451.37435168, 0.0, 319.5], [0.0, 451.37435168, 239.5], [0.0, 0.0, 1.0]])


def test_square_frames_are_bit_identical_to_resize_images():
    for side in (128, 200, 96):
        images = RNG.integers(0, 256, (2, side, side, 3), dtype=np.uint8)
        assert torch.equal(fit_images(images, 128), resize_images(images, 128))
    images = torch.as_tensor(RNG.integers(0, 256, (1, 128, 128, 3), dtype=np.uint8))
    assert torch.equal(fit_images(images, 128), images.permute(0, 3, 1, 2))  # already the model size


def test_wide_and_tall_frames_are_the_centre_square_resized():
    wide = RNG.integers(0, 256, (1, 480, 640, 3), dtype=np.uint8)
    assert torch.equal(fit_images(wide, 128), resize_images(wide[:, :, 80:560], 128))
    tall = RNG.integers(0, 256, (1, 641, 480, 3), dtype=np.uint8)
    assert torch.equal(fit_images(tall, 64), resize_images(tall[:, 80:560], 64))
    assert centre_square(480, 640) == (0, 80, 480)
    assert fit_images(RNG.integers(0, 256, (1, 1, 7, 3), dtype=np.uint8), 16).shape == (1, 3, 16, 16)


def blob_image(u, v, height=480, width=640, sigma=6.0):
    """(1, H, W, 3) uint8 image of a bright Gaussian blob centred at column u, row v."""
    vv, uu = np.mgrid[0:height, 0:width]
    g = 255.0 * np.exp(-((uu - u) ** 2 + (vv - v) ** 2) / (2 * sigma ** 2))
    return np.repeat(g[None, ..., None], 3, axis=3).round().astype(np.uint8)


def centroid(image_chw):
    g = image_chw[0].float().numpy()
    vv, uu = np.mgrid[0:g.shape[0], 0:g.shape[1]]
    return float((g * uu).sum() / g.sum()), float((g * vv).sum() / g.sum())


def project(k, p):
    uvw = k @ p
    return uvw[:2] / uvw[2]


def test_a_point_projects_onto_the_same_content_with_the_fitted_intrinsics():
    k128 = fit_intrinsics(K640, 480, 640, 128)
    np.testing.assert_allclose(k128[[0, 1, 0, 1], [0, 1, 2, 2]], [451.37435168 * 128 / 480] * 2 + [63.5, 63.5])
    for p in ([0.05, -0.03, 0.8], [-0.12, 0.10, 0.9], [0.0, 0.0, 1.0]):
        u, v = project(K640, np.asarray(p))
        fitted = fit_images(blob_image(u, v), 128)[0]
        np.testing.assert_allclose(centroid(fitted), project(k128, np.asarray(p)), atol=0.05)


def test_square_intrinsics_at_the_model_size_are_unchanged():
    k = np.array([[120.4, 0.0, 63.5], [0.0, 120.4, 63.5], [0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(fit_intrinsics(k, 128, 128, 128), k)


def test_fitted_depth_is_nearest_neighbour_and_matches_the_intrinsics():
    vv, uu = np.mgrid[0:480, 0:640]
    depth = (1000 * vv + uu).astype(np.uint32)  # each pixel names its source (row, column)
    out = fit_depth(depth, 128)
    assert out.shape == (128, 128) and out.dtype == depth.dtype
    assert np.isin(out, depth).all()  # no blended values
    src_v, src_u = out // 1000, out % 1000
    k128 = fit_intrinsics(K640, 480, 640, 128)
    # the fitted pixel (i, j) is the full-frame pixel whose centre is nearest to where K maps it
    j = np.arange(128)
    want_u = (j - k128[0, 2]) / k128[0, 0] * K640[0, 0] + K640[0, 2]
    want_v = (j - k128[1, 2]) / k128[1, 1] * K640[1, 1] + K640[1, 2]
    assert np.all(np.abs(src_u - want_u[None, :]) <= 0.5 + 1e-9)
    assert np.all(np.abs(src_v - want_v[:, None]) <= 0.5 + 1e-9)
    nan = np.full((48, 64), np.nan, np.float32)
    assert np.isnan(fit_depth(nan, 16)).all()
