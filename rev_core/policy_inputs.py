"""The inputs side of RevPolicy: the observation, the network calls and what the encoder sees.

`PolicyInputs` is the first base of `rev_core.policy.RevPolicy`: it declares the policy's state
(set by RevPolicy.__init__), runs the model's networks (traced or not, `abort` polled before
each) and turns an `Observation` into the encoder's input; `encoder_input` is shared with the
DP baseline (`rev_core.baselines.DpPolicy`).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch

from rev_core import actions as A
from rev_core.frame_fit import fit_images
from rev_core.pointcloud import CloudSettings, DepthFrame, cloud_from_frame
from rev_core.traced import TracedCall

if TYPE_CHECKING:
    from rev_core.config import EncoderConfig, RevConfig
    from rev_core.model import RevModel
    from rev_core.normalizer import Normalizer


class PlanAborted(Exception):
    """A step given up because `RevPolicy.abort` said so (the policy's state is as before it)."""


@dataclass
class Observation:
    """What the policy sees at one anchor step.

    Args:
        image: (H, W, 3) uint8 RGB of any size (fitted to the model input by rev_core.frame_fit).
        tcp_pose: (7,) measured pose x y z qx qy qz qw, m.
        gripper: gripper state in 0..1 (1 = closed; thresholded at 0.5).
        depth: the depth image with its intrinsics and base_T_camera (a
            `rev_core.pointcloud.DepthFrame`), aligned with `image`; required by
            `encoder.type: points` checkpoints, ignored by 'rgb' ones.
        state: (state_dim,) privileged simulator state (object pose, goal), required by the
            DIAGNOSTIC `encoder.type: state` checkpoints only (simulation, never a live robot).
    """

    image: np.ndarray
    tcp_pose: np.ndarray
    gripper: float
    depth: DepthFrame | None = None
    state: np.ndarray | None = None


def encoder_input(obs: Observation, enc: EncoderConfig, device: torch.device) -> torch.Tensor:
    """(1, 3, S, S) uint8 image, (1, M, 3|6) cloud or (1, state_dim) state of `obs`, as the
    encoder.type `enc` needs, on `device`."""
    if enc.type == 'points':
        if obs.depth is None:
            raise ValueError('this checkpoint observes point clouds: the Observation needs depth')
        cloud = cloud_from_frame(obs.depth, CloudSettings.from_encoder(enc), obs.image)
        return torch.as_tensor(np.asarray(cloud), dtype=torch.float32, device=device)[None]
    if enc.type == 'state':
        if obs.state is None or np.shape(obs.state) != (enc.state_dim,):
            raise ValueError(f'this DIAGNOSTIC checkpoint observes the simulator state: the Observation '
                             f'needs state ({enc.state_dim},); it runs in simulation only')
        return torch.as_tensor(np.asarray(obs.state), dtype=torch.float32, device=device)[None]
    return fit_images(np.asarray(obs.image)[None], enc.image_size).to(device)


class PolicyInputs:
    """The policy state every part of RevPolicy reads, the network calls and the encoder input."""

    model: RevModel
    cfg: RevConfig
    norm: Normalizer
    device: torch.device
    n1: int
    n2: int
    ddim_steps: int
    noise_scale: float
    generator: torch.Generator
    points: list[np.ndarray]     # referring points in order, m
    ks: list[int | None]         # their slots (None = not assigned)
    _history: list[np.ndarray]   # (8,) anchors
    abort: Callable[[], bool] | None
    _trace: bool
    _net: dict[str, TracedCall]

    @property
    def trace(self) -> bool:
        """True when the networks run as traces (`rev_core.traced.TracedCall`)."""
        return self._trace

    @trace.setter
    def trace(self, value: bool) -> None:
        self._trace = bool(value)
        self._net = {}

    def _run(self, name: str, *args):
        """Call the model's network `name` (encoder, tpp, gdh, ldh), traced when `trace` is on; a
        network replaced on the model gets a fresh trace. Raises PlanAborted when `abort` says so."""
        if self.abort is not None and self.abort():
            raise PlanAborted('step given up')
        module, call = getattr(self.model, name), self._net.get(name)
        if call is None or call.module is not module:
            call = self._net[name] = TracedCall(module, self._trace)
        return call(*args)

    @property
    def i(self) -> int:
        """Index of the last anchor in the history (the next segment starts there)."""
        return len(self._history) - 1

    @property
    def history(self) -> np.ndarray:
        """(i + 1, 8) anchor history."""
        return np.stack(self._history)

    def _action(self, tcp_pose, gripper) -> np.ndarray:
        a = A.make_action(np.asarray(tcp_pose, dtype=np.float64), np.asarray(gripper))
        a[A.ROT] = A.to_hemisphere(a[A.ROT], self.norm.quat_reference)
        return a

    def _proprio(self, obs: Observation) -> np.ndarray:
        """(8,) the pose + gripper the encoder sees: the measured ones, or for a checkpoint trained
        on commanded labels its own last commanded anchor (what its training proprioception was)."""
        if self.cfg.labels == 'commanded':
            return self._history[-1]
        return self._action(obs.tcp_pose, obs.gripper)

    def _encode(self, obs: Observation) -> torch.Tensor:
        proprio = self._tensor(self.norm.normalize(self._proprio(obs)))[None]
        return self._run('encoder', self._encoder_input(obs), proprio)  # (1, F)

    def _encoder_input(self, obs: Observation) -> torch.Tensor:
        """(1, 3, S, S) uint8 image, (1, M, 3|6) cloud or (1, state_dim) state, as the
        checkpoint's encoder.type needs."""
        return encoder_input(obs, self.cfg.encoder, self.device)

    def _tensor(self, x) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)

    def _padded_history(self) -> np.ndarray:
        known = np.zeros((self.n1, A.ACTION_DIM))
        known[: self.i + 1] = self.history
        return known
