"""Closed-loop baselines; each is a `rev_core.closed_loop.ClosedLoopPolicy`, as RevPolicy is.

* `DpPolicy` (`dp_concat`): the chunk diffusion head of `rev_core.dp_model`, the point
  concatenated to the observation; every step samples an H-action chunk from the current
  pose and returns its first N2 actions (entry 0 = the current pose, as a ReV segment).
* `DpPolicy(guidance_scale=s, condition_on_point=False)` (`guided` on a DP checkpoint): the
  same head with the point withheld, steered by `rev_core.guidance` during denoising.
* `GuidedRevPolicy` (`guided` on a ReV checkpoint): ReV's heads with the point withheld
  (no TPP, no inpainting of anchor k); the GDH's future anchors are guided instead.
* `WithheldPointPolicy` (`none`): any policy that never sees the point.

Guidance stops once the observed tcp has come within `release_radius_m` of the point (the
point is then behind the robot; pulling on every later chunk would only fight the task).
"""
from __future__ import annotations

import time

import numpy as np
import torch

from rev_core import actions as A
from rev_core import checkpoint as ck
from rev_core.closed_loop import ClosedLoopPolicy
from rev_core.config import RevConfig
from rev_core.dp_model import CHUNK_RESIDUAL, DELTA_SCALE, METHOD_FILE, DpModel, point_token
from rev_core.guidance import guidance_step, guided_ddim_sample
from rev_core.policy import RevPolicy, Segment
from rev_core.policy_inputs import encoder_input

RELEASE_RADIUS_M = 0.03


def load_dp_model(ckpt_dir):
    """(DpModel in eval mode with EMA weights, RevConfig, Normalizer, method info) of a dp_concat checkpoint."""
    from pathlib import Path
    info = ck.load_json(Path(ckpt_dir) / METHOD_FILE)
    cfg = ck.load_config(ckpt_dir)
    model = DpModel(cfg, info.get('horizon'), info.get('delta_scale', DELTA_SCALE), info.get('chunk', CHUNK_RESIDUAL))
    ck.load_into(model, Path(ckpt_dir) / ck.EMA_FILE)
    return model.eval(), cfg, ck.load_normalizer(ckpt_dir), info


class _PointRelease:
    """Guidance points in order; each is released once the tcp has come within radius_m of it."""

    def __init__(self, radius_m: float):
        self.radius_m, self.passed = radius_m, 0
        self.points: list[np.ndarray] = []

    def set(self, points):
        self.points = [] if points is None else [np.asarray(p, dtype=np.float64).reshape(3) for p in points]
        self.passed = 0

    def observe(self, tcp_pose) -> None:
        while self.active and np.linalg.norm(np.asarray(tcp_pose)[:3] - self.point) <= self.radius_m:
            self.passed += 1

    @property
    def point(self):
        """(3,) the first point not yet passed, or None."""
        return self.points[self.passed] if self.active else None

    @property
    def active(self) -> bool:
        return self.passed < len(self.points)


class DpPolicy:
    """Sliding-window chunk diffusion policy.

    Args:
        model: DpModel (eval mode).
        cfg: its RevConfig.
        normalizer: its Normalizer.
        condition_on_point: concatenate the point to the observation (dp_concat); False withholds it.
        guidance_scale: guidance step size towards the point (0 = none; see rev_core.guidance).
        release_radius_m: guidance stops once the tcp was this close to the point.
        ddim_steps: DDIM steps (default cfg.diffusion.ddim_steps).
        seed: sampler noise seed.
        num_threads: torch threads (None leaves torch's setting).
    """

    def __init__(self, model: DpModel, cfg: RevConfig, normalizer, condition_on_point=True, guidance_scale=0.0,
                 release_radius_m=RELEASE_RADIUS_M, ddim_steps=None, seed=0, num_threads=1):
        if num_threads is not None:
            torch.set_num_threads(num_threads)
        self.model, self.cfg, self.norm = model.eval(), cfg, normalizer
        self.condition_on_point, self.guidance_scale = condition_on_point, float(guidance_scale)
        self.ddim_steps = ddim_steps or cfg.diffusion.ddim_steps
        self.n1, self.n2 = cfg.trajectory.n1, cfg.trajectory.n2
        self.generator = torch.Generator().manual_seed(seed)
        self.k, self.device = None, torch.device('cpu')
        self.release = _PointRelease(release_radius_m)
        self._steps = 0
        self._last: np.ndarray | None = None  # the last commanded action (set by reset)

    @classmethod
    def from_checkpoint(cls, ckpt_dir, **kw) -> 'DpPolicy':
        model, cfg, normalizer, _ = load_dp_model(ckpt_dir)
        return cls(model, cfg, normalizer, **kw)

    @property
    def i(self) -> int:
        return self._steps

    @property
    def done(self) -> bool:
        """True after N1 - 1 chunks (the same episode length as ReV)."""
        return self._steps >= self.n1 - 1

    def reset(self, tcp_pose7, gripper) -> None:
        self._steps, self._last = 0, self._action(tcp_pose7, gripper)
        self.release.set(self.release.points)

    def set_referring_point(self, p3) -> None:
        self.set_referring_points(None if p3 is None else [p3])

    def set_referring_points(self, points, new: bool | None = None) -> str:
        """Points in order; the DP is conditioned on the first one the tcp has not yet passed
        (`new` is not needed: there are no slots to keep)."""
        self.release.set(points)
        return 'new'

    @property
    def point(self):
        """(3,) the point the DP is conditioned on: the first not yet passed, else the last; or None."""
        points = self.release.points
        return self.release.point if self.release.active else (points[-1] if points else None)

    def _action(self, tcp_pose, gripper) -> np.ndarray:
        a = A.make_action(np.asarray(tcp_pose, dtype=np.float64), np.asarray(gripper))
        a[A.ROT] = A.to_hemisphere(a[A.ROT], self.norm.quat_reference)
        return a

    def _tensor(self, x) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32)

    def step(self, obs) -> Segment:
        """Sample a chunk from `obs` and return its first N2 actions as a Segment."""
        t0 = time.perf_counter()
        current = self._action(obs.tcp_pose, obs.gripper)
        if self.cfg.labels == 'commanded' and self._steps > 0 and self._last is not None:
            current = self._last  # trained on commanded labels: continue from the last command
        if self.done:
            return self._hold(current)
        self.release.observe(obs.tcp_pose)
        with torch.no_grad():
            start = self._tensor(self.norm.normalize(current))[None]  # (1, 8)
            feat = self.model.encoder(encoder_input(obs, self.cfg.encoder, self.device), start)  # as ReV's
            has = torch.tensor([self.condition_on_point and self.point is not None])
            pt = self._tensor(self.norm.normalize_point(self.point if self.point is not None else np.zeros(3)))[None]
            cond = self.model.condition(feat, torch.tensor([self._steps]), point_token(pt, has))
            mask = self.model.known_mask(1)
            known = torch.zeros(1, self.model.horizon, A.ACTION_DIM)
            known[0, 0] = self.model.to_delta(start[:, None].expand(1, self.model.horizon, A.ACTION_DIM))[0, 0]
            known[0, 0, A.GRIPPER] = start[0, A.GRIPPER]

            def denoise(z, t):
                return self.model.denoiser(z, mask, t, cond)
            z = guided_ddim_sample(denoise, self.model.schedule, known, mask, self.ddim_steps, self.generator,
                                   self._guide(start))
            chunk = self.norm.unnormalize(self.model.from_delta(z, start)[0].double().numpy())
        chunk[:, A.ROT] = A.to_hemisphere(chunk[:, A.ROT], self.norm.quat_reference)
        chunk[:, A.GRIPPER] = A.binarize_gripper(chunk[:, A.GRIPPER])
        chunk[0] = current
        seg = chunk[: self.n2]
        self._last = seg[-1].copy()
        self._steps += 1
        return Segment(A.to_wire_quat_pose(seg[:, A.POSE]), seg[:, A.GRIPPER].copy(), self._steps - 1,
                       self._wire(chunk), None, {'total_ms': (time.perf_counter() - t0) * 1e3})

    def _guide(self, start):
        if self.guidance_scale <= 0 or not self.release.active:
            return None
        off, sc = (torch.as_tensor(v[A.TRANS], dtype=torch.float32) for v in (self.norm.offset, self.norm.scale))
        point = self._tensor(self.release.point)

        def guide(x0):
            x = self.model.from_delta(x0, start).clone()  # (1, H, 8) normalised chunk
            x[..., A.TRANS] = (guidance_step(x[..., A.TRANS] * sc + off, point, self.guidance_scale) - off) / sc
            x[:, 0] = start  # entry 0 stays the current pose (it is inpainted anyway)
            return self.model.to_delta(x)
        return guide

    def _wire(self, x: np.ndarray) -> np.ndarray:
        out = x.copy()
        out[:, A.ROT] = A.to_wire_quat(out[:, A.ROT])
        return out

    def _hold(self, current) -> Segment:
        fine = np.repeat(current[None], self.n2, axis=0)
        return Segment(A.to_wire_quat_pose(fine[:, A.POSE]), fine[:, A.GRIPPER].copy(), self._steps,
                       self._wire(fine), None, {'total_ms': 0.0})


class GuidedRevPolicy(RevPolicy):
    """ReV's heads with the point withheld, the GDH anchors guided towards it (MPD-style).

    Args: as RevPolicy, plus guidance_scale (step size, see rev_core.guidance) and
        release_radius_m.
    """

    def __init__(self, *args, guidance_scale=0.5, release_radius_m=RELEASE_RADIUS_M, **kw):
        super().__init__(*args, **kw)
        self.guidance_scale = float(guidance_scale)
        self.release = _PointRelease(release_radius_m)

    @classmethod  # options by keyword only (as rev_core.methods.load_method passes them), hence the override
    def from_checkpoint(cls, ckpt_dir, guidance_scale=0.5, **kw) -> 'GuidedRevPolicy':  # type: ignore[override]
        model, cfg, normalizer = ck.load_model(ckpt_dir, ema=True)
        return cls(model, cfg, normalizer, guidance_scale=guidance_scale, **kw)

    def set_referring_point(self, p3) -> None:
        """Keep the point for guidance only (ReV's own steering never sees it)."""
        self.set_referring_points(None if p3 is None else [p3])

    def set_referring_points(self, points, new: bool | None = None) -> str:
        """Keep the points for guidance only, in order (`new` is not needed: no slots to keep)."""
        self.release.set(points)
        return 'new'

    def reset(self, tcp_pose7, gripper) -> None:
        super().reset(tcp_pose7, gripper)
        self.release.set(self.release.points)

    def step(self, obs) -> Segment:
        self.release.observe(obs.tcp_pose)
        return super().step(obs)

    def _predict_anchors(self, feat) -> np.ndarray:
        known, mask = self._gdh_known()
        m = self._tensor(mask)[None].bool()
        guide = self._guide() if self.guidance_scale > 0 and self.release.active else None

        def denoise(z, t):
            return self.model.gdh(z, m, t, feat)
        z = guided_ddim_sample(denoise, self.model.schedule, self._tensor(self.norm.normalize(known))[None], m,
                               self.ddim_steps, self.generator, guide)
        return self._to_physical(z[0], known, mask)

    def _guide(self):
        """x0 (1, N1, 8) normalised -> x0 with its translations guided towards the point."""
        off, sc = (torch.as_tensor(v[A.TRANS], dtype=torch.float32) for v in (self.norm.offset, self.norm.scale))
        point = self._tensor(self.release.point)

        def guide(x0):
            out = x0.clone()
            out[..., A.TRANS] = (guidance_step(x0[..., A.TRANS] * sc + off, point, self.guidance_scale) - off) / sc
            return out
        return guide


class WithheldPointPolicy:
    """Wraps a policy so that it never sees the referring point (the `none` baseline)."""

    def __init__(self, policy: ClosedLoopPolicy):
        self.policy = policy

    def set_referring_point(self, p3) -> None:
        """Ignored: the point is only used by the evaluation (RePR), not by the policy."""

    def set_referring_points(self, points, new: bool | None = None) -> str:
        """Ignored likewise."""
        return 'ignored'

    def reset(self, tcp_pose7, gripper) -> None:
        self.policy.reset(tcp_pose7, gripper)

    def step(self, obs) -> Segment:
        return self.policy.step(obs)

    @property
    def done(self) -> bool:
        return self.policy.done

    def __getattr__(self, name):
        return getattr(self.policy, name)
