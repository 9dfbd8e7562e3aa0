"""An untrained tiny ReV model for policy tests: the maths (masks, slots, exactness) holds
without training."""
import torch

from rev_core.dataset import TrainingSet
from rev_core.model import RevModel
from rev_core.policy import Observation, RevPolicy
from rev_core.synthetic import make_demos, tiny_config


def tiny_parts(n1: int, n2: int, ddim_steps: int = 3):
    """(model, config, normaliser, first demo) of an untrained model with N1 = n1, N2 = n2."""
    cfg = tiny_config(n1=n1, n2=n2)
    cfg.diffusion.ddim_steps = ddim_steps
    demos = make_demos(2, image_size=32, steps=40)
    torch.manual_seed(0)
    return RevModel(cfg).eval(), cfg, TrainingSet(demos, cfg).normalizer, demos[0]


def tiny_policy(parts, **kw):
    """A RevPolicy on `parts`, reset at the demo's first pose; returns (policy, demo)."""
    model, cfg, norm, demo = parts
    pol = RevPolicy(model, cfg, norm, **kw)
    pol.reset(demo.tcp[0], demo.gripper[0])
    return pol, demo


def observation(pol, demo):
    """The observation at the policy's last history anchor (the demo's first image)."""
    h = pol.history[-1]
    return Observation(demo.images[0], h[:7], h[7])


# A model YAML small enough that `rev train` runs a few steps in seconds (CLI tests).
TINY_TRAIN_YAML = """
encoder: {image_size: 32, channels: [8, 8], proprio_hidden: 16, feature_dim: 32}
global_head: {width: 32, layers: 1, heads: 2}
local_head: {width: 32, layers: 1, heads: 2}
slot_transformer: {width: 32, layers: 1, heads: 2}
train: {batch_size: 4, warmup_steps: 1, log_every: 1, checkpoint_every: 1000}
"""
