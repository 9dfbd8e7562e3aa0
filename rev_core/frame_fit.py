"""Camera frames of any size -> the square model input, the same way in training and inference.

    (H, W) frame ──centre crop (the longer side cut symmetrically)──> (S, S), S = min(H, W)
        ──antialiased bilinear resize (colour) or nearest neighbour (depth)──> (size, size)

A square frame is only resized (bit-identical to `rev_core.encoder.resize_images`), so
checkpoints trained on square sim images see the same input as before. A 4:3 camera (e.g. a
RealSense at 640x480) rendered or built with the same vertical field of view as a square one
shows the same view in its centre square. `fit_intrinsics` moves a 3x3 K along, with pixel
centres at integer coordinates (cx = (W - 1) / 2 for a centred principal point, as the sim
camera and ROS camera_info use). Pure numpy / torch.

The points encoder does not go through here: `rev_core.pointcloud.cloud_from_frame` deprojects
the full depth image with its own K into base_link metres, crops the workspace box and
down-samples on a voxel grid, so the cloud does not depend on the camera's size or aspect.
"""
import numpy as np

from rev_core.encoder import resize_images


def centre_square(height: int, width: int) -> tuple:
    """(top, left, side) of the centred square crop of an image, px."""
    side = min(int(height), int(width))
    return (int(height) - side) // 2, (int(width) - side) // 2, side


def fit_images(images, size: int):
    """Colour frames to the model input (centre square, then `resize_images`).

    Args:
        images: (K, H, W, 3) uint8 numpy array or tensor, any H and W >= 1.
        size: model resolution (encoder.image_size), px.

    Returns:
        (K, 3, size, size) uint8 tensor.
    """
    top, left, side = centre_square(*images.shape[1:3])
    return resize_images(images[:, top:top + side, left:left + side], size)


def fit_intrinsics(k: np.ndarray, height: int, width: int, size: int) -> np.ndarray:
    """The intrinsics of a (height, width) frame after `fit_images` / `fit_depth` to `size`.

    Args:
        k: (3, 3) intrinsics of the full frame, px.
        height: frame height, px.
        width: frame width, px.
        size: model resolution, px.

    Returns:
        (3, 3) float64 intrinsics of the (size, size) image: the principal point shifted by the
        crop offset, then everything scaled by size / side (pixel centres kept aligned).
    """
    top, left, side = centre_square(height, width)
    scale = size / side
    out = np.array(k, dtype=np.float64)
    out[0, 2] -= left
    out[1, 2] -= top
    out[:2, :2] *= scale
    out[:2, 2] = (out[:2, 2] + 0.5) * scale - 0.5
    return out


def fit_depth(depth: np.ndarray, size: int) -> np.ndarray:
    """A depth image cropped and scaled like `fit_images`, by nearest neighbour (no blended depths).

    Args:
        depth: (H, W) depth, any units and dtype (invalid readings stay as they are).
        size: model resolution, px.

    Returns:
        (size, size) array of the input's dtype.
    """
    depth = np.asarray(depth)
    top, left, side = centre_square(*depth.shape)
    idx = np.minimum(((np.arange(size) + 0.5) * side / size).astype(np.int64), side - 1)
    return depth[np.ix_(top + idx, left + idx)]
