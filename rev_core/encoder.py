"""Observation encoders trained from scratch, each fused with a proprioception MLP.

    type     input (per sample)                 encoder
    rgb      (3, S, S) uint8 image              CNN + spatial-softmax keypoints (ObservationEncoder)
    points   (M, 3|6) cloud in base_link, m     DP3-style per-point MLP + max-pool (PointCloudEncoder)
    state    (state_dim,) privileged state      MLP (StateEncoder; a diagnostic, never bundled)

`make_encoder(cfg)` builds the one the config names; `input_keys(cfg)` are the batch keys of
its observation and segment inputs.
"""
import torch
import torch.nn.functional as F
from einops import rearrange
from torch import nn

from rev_core import actions as A
from rev_core.config import EncoderConfig

PROPRIO_DIM = 8  # tcp pose (7) + gripper (1), normalised like an action
OBS_POINTS, SEG_POINTS = 'obs_points', 'seg_points'
OBS_STATE, SEG_STATE = 'obs_state', 'seg_state'
INPUT_KEYS = {'rgb': (A.OBS_IMAGE, A.SEG_IMAGE), 'points': (OBS_POINTS, SEG_POINTS),
              'state': (OBS_STATE, SEG_STATE)}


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

    BLOCK = 3  # modules per conv layer in `cnn`: Conv2d, GroupNorm, SiLU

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
        # the module index in `cnn` after which each extra keypoint layer's map is read
        self.taps = {self.BLOCK * n + self.BLOCK - 1 for n in cfg.extra_keypoint_layers}
        n_keypoints = c_in + sum(cfg.channels[n] for n in cfg.extra_keypoint_layers)
        self.proprio = nn.Sequential(nn.Linear(PROPRIO_DIM, cfg.proprio_hidden), nn.SiLU(),
                                     nn.Linear(cfg.proprio_hidden, cfg.proprio_hidden))
        self.fuse = nn.Sequential(nn.Linear(2 * n_keypoints + cfg.proprio_hidden, cfg.feature_dim), nn.SiLU(),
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
        kps = []
        for n, module in enumerate(self.cnn):
            x = module(x)
            if n in self.taps:
                kps.append(self.keypoints(x))  # finer grid of an earlier layer
        kps.append(self.keypoints(x))  # (B, 2C) of the last layer
        return self.fuse(torch.cat(kps + [self.proprio(proprio)], dim=-1))


def _proprio_mlp(cfg: EncoderConfig) -> nn.Module:
    return nn.Sequential(nn.Linear(PROPRIO_DIM, cfg.proprio_hidden), nn.SiLU(),
                         nn.Linear(cfg.proprio_hidden, cfg.proprio_hidden))


def _fuse_mlp(cfg: EncoderConfig, width: int) -> nn.Module:
    return nn.Sequential(nn.Linear(width + cfg.proprio_hidden, cfg.feature_dim), nn.SiLU(),
                         nn.Linear(cfg.feature_dim, cfg.feature_dim))


class PointCloudEncoder(nn.Module):
    """(cloud, proprio) -> observation feature, after DP3's encoder.

    Points are centred on the crop box and scaled by its half extent (about [-1, 1]); colour
    channels, when present, go from 0..1 to -1..1. Each point passes Linear + LayerNorm + ReLU
    layers (`point_widths`), the cloud is max-pooled over its points and projected
    (Linear + LayerNorm) to `point_feature`, then fused with the proprioception.

    Args:
        cfg: encoder configuration.
    """

    centre: torch.Tensor  # buffers (declared: nn.Module's __getattr__ types them as Tensor | Module)
    half_extent: torch.Tensor

    def __init__(self, cfg: EncoderConfig):
        super().__init__()
        lo, hi = torch.tensor(cfg.crop_min), torch.tensor(cfg.crop_max)
        self.register_buffer('centre', (lo + hi) / 2, persistent=False)
        self.register_buffer('half_extent', (hi - lo) / 2, persistent=False)
        self.channels = 6 if cfg.use_color else 3
        layers, c_in = [], self.channels
        for c in cfg.point_widths:
            layers += [nn.Linear(c_in, c), nn.LayerNorm(c), nn.ReLU()]
            c_in = c
        self.point_mlp = nn.Sequential(*layers)
        self.project = nn.Sequential(nn.Linear(c_in, cfg.point_feature), nn.LayerNorm(cfg.point_feature))
        self.proprio = _proprio_mlp(cfg)
        self.fuse = _fuse_mlp(cfg, cfg.point_feature)

    def forward(self, cloud: torch.Tensor, proprio: torch.Tensor) -> torch.Tensor:
        """Encode.

        Args:
            cloud: (B, M, 3) xyz in base_link, m, or (B, M, 6) with colour 0..1.
            proprio: (B, 8) normalised pose + gripper.

        Returns:
            (B, feature_dim) features.
        """
        xyz = (cloud[..., :3] - self.centre) / self.half_extent
        x = torch.cat([xyz, cloud[..., 3:] * 2.0 - 1.0], dim=-1) if self.channels == 6 else xyz
        pooled = self.point_mlp(x).amax(dim=1)  # (B, C)
        return self.fuse(torch.cat([self.project(pooled), self.proprio(proprio)], dim=-1))


class StateEncoder(nn.Module):
    """(privileged state, proprio) -> observation feature. DIAGNOSTIC only: the state is the
    simulator's object pose (and goal), which a real robot does not observe.

    Args:
        cfg: encoder configuration.
    """

    def __init__(self, cfg: EncoderConfig):
        super().__init__()
        self.state = nn.Sequential(nn.Linear(cfg.state_dim, cfg.feature_dim), nn.SiLU(),
                                   nn.Linear(cfg.feature_dim, cfg.feature_dim))
        self.proprio = _proprio_mlp(cfg)
        self.fuse = _fuse_mlp(cfg, cfg.feature_dim)

    def forward(self, state: torch.Tensor, proprio: torch.Tensor) -> torch.Tensor:
        """(B, state_dim), (B, 8) -> (B, feature_dim)."""
        return self.fuse(torch.cat([self.state(state), self.proprio(proprio)], dim=-1))


def make_encoder(cfg: EncoderConfig) -> nn.Module:
    """The encoder named by cfg.type ('rgb', 'points' or 'state')."""
    return {'rgb': ObservationEncoder, 'points': PointCloudEncoder, 'state': StateEncoder}[cfg.type](cfg)


def input_keys(cfg: EncoderConfig) -> tuple:
    """(observation key, segment key) of the encoder's input in a training batch."""
    return INPUT_KEYS[cfg.type]
