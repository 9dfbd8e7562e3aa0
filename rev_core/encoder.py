"""Observation encoder trained from scratch: small CNN + spatial softmax + proprio MLP."""
import torch
import torch.nn.functional as F
from einops import rearrange
from torch import nn

from rev_core.config import EncoderConfig

PROPRIO_DIM = 8  # tcp pose (7) + gripper (1), normalised like an action


def resize_images(images, size: int) -> torch.Tensor:
    """Camera images to the model resolution, kept as uint8.

    Args:
        images: (K, H, W, 3) uint8 numpy array or tensor.
        size: output side, px.

    Returns:
        (K, 3, size, size) uint8 tensor (area/antialiased bilinear resize).
    """
    x = torch.as_tensor(images)
    x = rearrange(x, 'k h w c -> k c h w').float()
    if x.shape[-2:] != (size, size):
        x = F.interpolate(x, size=(size, size), mode='bilinear', antialias=True, align_corners=False)
    return x.round().clamp(0, 255).to(torch.uint8)


class SpatialSoftmax(nn.Module):
    """Feature maps (B, C, H, W) -> expected keypoint coordinates (B, 2C) in [-1, 1].

    The maps come out of GroupNorm + SiLU. (Raw maps with a learned temperature were tried:
    on synthetic data that encoder ignored the image entirely after 1500 steps.)
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, h, w = x.shape
        attn = torch.softmax(rearrange(x, 'b c h w -> b c (h w)'), dim=-1)  # (B, C, HW)
        ys, xs = torch.meshgrid(torch.linspace(-1, 1, h, device=x.device),
                                torch.linspace(-1, 1, w, device=x.device), indexing='ij')
        grid = torch.stack([xs.flatten(), ys.flatten()], dim=-1)  # (HW, 2)
        return rearrange(attn @ grid, 'b c two -> b (c two)')


class ObservationEncoder(nn.Module):
    """(image, proprio) -> observation feature.

    Args:
        cfg: encoder configuration.
    """

    def __init__(self, cfg: EncoderConfig):
        super().__init__()
        layers, c_in = [], 3
        for n, c in enumerate(cfg.channels):
            stride = 2 if n < len(cfg.channels) - 1 else 1
            kernel = 5 if n == 0 else 3
            groups = 4 if c % 4 == 0 else 1
            layers += [nn.Conv2d(c_in, c, kernel, stride, kernel // 2), nn.GroupNorm(groups, c), nn.SiLU()]
            c_in = c
        self.cnn = nn.Sequential(*layers)
        self.keypoints = SpatialSoftmax()
        self.proprio = nn.Sequential(nn.Linear(PROPRIO_DIM, cfg.proprio_hidden), nn.SiLU(),
                                     nn.Linear(cfg.proprio_hidden, cfg.proprio_hidden))
        self.fuse = nn.Sequential(nn.Linear(2 * c_in + cfg.proprio_hidden, cfg.feature_dim), nn.SiLU(),
                                  nn.Linear(cfg.feature_dim, cfg.feature_dim))

    def forward(self, image: torch.Tensor, proprio: torch.Tensor) -> torch.Tensor:
        """Encode.

        Args:
            image: (B, 3, S, S) uint8 at the model resolution.
            proprio: (B, 8) normalised pose + gripper.

        Returns:
            (B, feature_dim) features.
        """
        x = image.float() / 127.5 - 1.0
        kp = self.keypoints(self.cnn(x))  # (B, 2C)
        return self.fuse(torch.cat([kp, self.proprio(proprio)], dim=-1))
