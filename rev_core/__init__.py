"""rev_core: the ReV method (numpy, scipy, torch; no rclpy, no pybullet).

The three names most users need: the configuration, the closed-loop policy and training.
"""
from rev_core.config import RevConfig
from rev_core.policy import Observation, RevPolicy, Segment
from rev_core.train import train

__all__ = ['RevConfig', 'RevPolicy', 'Observation', 'Segment', 'train']
