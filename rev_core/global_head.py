"""Global diffusion head (GDH): denoises the N1-anchor sequence (paper eq. 1)."""
from torch import nn

from rev_core.actions import ACTION_DIM
from rev_core.config import GlobalHeadConfig
from rev_core.layers import SequenceDenoiser


class GlobalHead(nn.Module):
    """f_GDH(A' | O, A'_-): condition = the observation feature token.

    History anchors and the referring translation enter through inpainting (known entries
    and their mask are part of each token, see `SequenceDenoiser`).

    Args:
        cfg: transformer size.
        n1: number of anchors.
        feature_dim: width of the observation feature.
    """

    def __init__(self, cfg: GlobalHeadConfig, n1: int, feature_dim: int):
        super().__init__()
        self.obs = nn.Linear(feature_dim, cfg.width)
        self.denoiser = SequenceDenoiser(cfg, n1, ACTION_DIM)

    def forward(self, z, mask, t, obs_feature):
        """Predict for the anchors.

        Args:
            z: (B, N1, 8) noisy anchors.
            mask: (B, N1, 8) known mask.
            t: (B,) diffusion step.
            obs_feature: (B, F) observation feature at the current anchor.

        Returns:
            (B, N1, 8) prediction (x0 or epsilon).
        """
        cond = self.obs(obs_feature)[:, None]  # (B, 1, W)
        return self.denoiser(z, mask, t, cond)
