"""Configuration dataclasses of the ReV method; `config/models/rev.yaml` is generated from them by
`rev config dump`.

Every field has an entry in its class's `Args:`; `__post_init__` validates it and derived
values are properties. `RevConfig.from_dict` / `to_dict` round-trip through JSON and YAML,
and a checkpoint stores the `to_dict()` of the config it was trained with (`config.json`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import yaml

SCHEDULES = ('squaredcos', 'linear')
PREDICTIONS = ('sample', 'epsilon')
INPAINT_CONTEXTS = ('clean', 'noised')
NORMALIZATIONS = ('minmax', 'meanstd')
ENCODER_TYPES = ('rgb', 'points', 'state')


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


@dataclass
class TrajectoryConfig:
    """Fixed trajectory lengths (see `rev_core.trajectory` for the layout diagram).

    Args:
        n1: number of anchors N1 produced by the global head (>= 3).
        n2: fine actions per segment N2, both end points included (>= 2).
        dt: control period of the fine actions, s.
    """

    n1: int = 16
    n2: int = 9
    dt: float = 1.0 / 30.0

    def __post_init__(self):
        _check(self.n1 >= 3, f'n1 must be >= 3, got {self.n1}')
        _check(self.n2 >= 2, f'n2 must be >= 2, got {self.n2}')
        _check(self.dt > 0, f'dt must be > 0, got {self.dt}')

    @property
    def n(self) -> int:
        """Total number of fine actions N = (N1 - 1) * (N2 - 1) + 1."""
        return (self.n1 - 1) * (self.n2 - 1) + 1

    @property
    def n_segments(self) -> int:
        """Number of LDH segments, N1 - 1."""
        return self.n1 - 1


@dataclass
class EncoderConfig:
    """Observation encoder (`rev_core.encoder`) fused with a proprioception MLP.

    Args:
        type: 'rgb' (small CNN with spatial-softmax keypoints on the colour image), 'points'
            (DP3-style per-point MLP + max-pool on the depth point cloud, the paper's
            observation) or 'state' (a DIAGNOSTIC with privileged simulator state: the
            object pose; never a bundled product).
        image_size: side of the square model input, px (camera images of any size are centre-cropped
            to a square and resized to it: rev_core.frame_fit).
        channels: output channels of the conv layers; the last one is the keypoint count.
        extra_keypoint_layers: indices of earlier conv layers whose maps also give spatial-softmax
            keypoints (finer grids: layer 0 of a 128 px input is 64 x 64), e.g. [0] for
            pixel-precise colour blobs; [] = the last layer only.
        proprio_hidden: hidden width of the proprioception MLP.
        feature_dim: width of the observation feature fed to every head.
        num_points: points per cloud M ('points').
        crop_min: lower corner (x, y, z) of the workspace box the cloud is cropped to, m.
        crop_max: upper corner, m.
        table_z: table-top height in base_link, m; the plane is removed.
        table_margin_m: points at most this far above the table top are dropped, m.
        sampling: down-sampling to M points, 'voxel' (voxel grid + seeded random choice) or
            'fps' (voxel grid + farthest-point sampling); both deterministic.
        voxel_m: voxel edge of the grid, m.
        use_color: append the pixel colour to each point (6 channels instead of 3).
        point_widths: widths of the per-point MLP layers (each Linear + LayerNorm + ReLU).
        point_feature: width of the max-pooled cloud feature after the projection.
        point_jitter_m: std of the Gaussian noise added to every training point, m (0 = off;
            never at inference).
        state_dim: size of the privileged state vector ('state').
    """

    type: str = 'rgb'
    image_size: int = 64
    channels: list = field(default_factory=lambda: [8, 16, 32, 32])
    extra_keypoint_layers: list = field(default_factory=list)
    proprio_hidden: int = 64
    feature_dim: int = 128
    num_points: int = 512
    crop_min: list = field(default_factory=lambda: [0.0, -0.4, 0.0])
    crop_max: list = field(default_factory=lambda: [0.6, 0.4, 0.4])
    table_z: float = 0.0
    table_margin_m: float = 0.004
    sampling: str = 'voxel'
    voxel_m: float = 0.005
    use_color: bool = False
    point_widths: list = field(default_factory=lambda: [64, 128, 256])
    point_feature: int = 64
    point_jitter_m: float = 0.0
    state_dim: int = 10

    def __post_init__(self):
        _check(self.image_size >= 16, f'image_size must be >= 16, got {self.image_size}')
        _check(len(self.channels) >= 2 and all(c > 0 for c in self.channels),
               f'channels must list >= 2 positive ints, got {self.channels}')
        self.channels = [int(c) for c in self.channels]
        self.extra_keypoint_layers = sorted({int(n) for n in self.extra_keypoint_layers})
        _check(all(0 <= n < len(self.channels) - 1 for n in self.extra_keypoint_layers),
               f'extra_keypoint_layers must index conv layers before the last, got {self.extra_keypoint_layers}')
        _check(self.feature_dim > 0 and self.proprio_hidden > 0, 'widths must be > 0')
        _check(self.type in ENCODER_TYPES, f'encoder type must be one of {ENCODER_TYPES}, got {self.type!r}')
        _check(self.sampling in ('voxel', 'fps'), f"sampling must be 'voxel' or 'fps', got {self.sampling!r}")
        self.crop_min = [float(v) for v in self.crop_min]
        self.crop_max = [float(v) for v in self.crop_max]
        _check(len(self.crop_min) == 3 and len(self.crop_max) == 3
               and all(a < b for a, b in zip(self.crop_min, self.crop_max)), 'crop box needs 3 values, min < max')
        self.point_widths = [int(c) for c in self.point_widths]
        _check(self.num_points >= 1 and self.point_widths and min(self.point_widths) > 0 and self.point_feature > 0,
               'num_points, point_widths and point_feature must be > 0')
        _check(self.voxel_m > 0 and self.point_jitter_m >= 0 and self.state_dim > 0,
               'voxel_m and state_dim must be > 0, point_jitter_m >= 0')


@dataclass
class TransformerConfig:
    """Shared fields of the small pre-norm transformers.

    Args:
        width: token width d_model.
        layers: number of encoder layers.
        heads: attention heads (must divide width).
        ff_mult: feed-forward width = ff_mult * width.
        dropout: dropout probability.
    """

    width: int = 128
    layers: int = 2
    heads: int = 4
    ff_mult: int = 2
    dropout: float = 0.0

    def __post_init__(self):
        _check(self.width > 0 and self.layers > 0, 'width and layers must be > 0')
        _check(self.width % self.heads == 0, f'heads {self.heads} must divide width {self.width}')
        _check(0.0 <= self.dropout < 1.0, f'dropout must be in [0, 1), got {self.dropout}')


@dataclass
class GlobalHeadConfig(TransformerConfig):
    """GDH denoiser over the N1 anchors (fields as `TransformerConfig`)."""


@dataclass
class LocalHeadConfig(TransformerConfig):
    """LDH denoiser over the N2 fine actions of one segment (other fields as `TransformerConfig`).

    Args:
        residual_scale: the LDH denoises (segment - chord) * residual_scale, the chord being the
            straight line between the two anchors in normalised space; 0 denoises the segment
            itself. Residuals are mm-scale, so the scale brings them to unit order; the chord
            makes the output smooth even where the regression is imperfect.
    """

    residual_scale: float = 10.0

    def __post_init__(self):
        super().__post_init__()
        _check(self.residual_scale >= 0, 'residual_scale must be >= 0')


@dataclass
class SlotTransformerConfig(TransformerConfig):
    """TPP encoder over the N1 T-P slots + referring point + observation token.

    Args:
        slot_pe: temporal-position embedding of the slots, 'sinusoidal' (fixed) or 'learned'.
        gripper_guard: inference only: [before, after] slots around each gripper change of
            the unsteered plan that TPP leaves free ([0, 0] = the paper's argmax; see
            rev_core.policy.RevPolicy). Per task, because a gripper that closes at the start
            (push) has no grasp to protect.
    """

    width: int = 64
    slot_pe: str = 'sinusoidal'
    gripper_guard: list = field(default_factory=lambda: [4, 3])

    def __post_init__(self):
        super().__post_init__()
        _check(self.slot_pe in ('sinusoidal', 'learned'), f'bad slot_pe {self.slot_pe}')
        _check(len(self.gripper_guard) == 2 and min(self.gripper_guard) >= 0,
               f'gripper_guard must be [before, after] >= 0, got {self.gripper_guard}')


@dataclass
class DiffusionConfig:
    """DDPM training schedule and DDIM inference.

    Args:
        train_steps: number of DDPM noise levels T used in training.
        ddim_steps: DDIM denoising steps at inference (<= train_steps).
        schedule: beta schedule, 'squaredcos' (Nichol & Dhariwal) or 'linear'.
        prediction: what the heads regress: 'sample' (x0) or 'epsilon' (noise).
        inpaint_context: how known entries enter z_t: 'clean' (their exact values, the
            model also sees the mask) or 'noised' (their values noised to the step's level).
        clip_sample: clamp of the x0 estimate in normalised units.
    """

    train_steps: int = 100
    ddim_steps: int = 10
    schedule: str = 'squaredcos'
    prediction: str = 'sample'
    inpaint_context: str = 'clean'
    clip_sample: float = 5.0

    def __post_init__(self):
        _check(self.train_steps >= 2, 'train_steps must be >= 2')
        _check(1 <= self.ddim_steps <= self.train_steps, 'need 1 <= ddim_steps <= train_steps')
        _check(self.schedule in SCHEDULES, f'schedule must be one of {SCHEDULES}')
        _check(self.prediction in PREDICTIONS, f'prediction must be one of {PREDICTIONS}')
        _check(self.inpaint_context in INPAINT_CONTEXTS,
               f'inpaint_context must be one of {INPAINT_CONTEXTS}')
        _check(self.clip_sample > 0, 'clip_sample must be > 0')


@dataclass
class RecipeConfig:
    """Data recipe: synthetic referring actions blended in with a 7th-order polynomial.

    Args:
        perturb_prob: probability that a training sample gets a referring action.
        sigma_m: standard deviation of the Gaussian translation perturbation, m.
        workspace_min: lower corner (x, y, z) of the box the perturbed point is clipped to, m.
        workspace_max: upper corner (x, y, z), m.
        blend_half_window: fine steps on each side of the perturbed action that are blended.
        split_mean: mean of the Gaussian history/future split index i, as a fraction of N1.
        split_std: standard deviation of i, as a fraction of N1.
        gripper_guard_steps: fine steps on each side of a gripper change that no blend window
            may reach (0 = the paper's recipe: any slot).
        passed_point_prob: probability that a sample's history already went through a
            synthetic referring action (slot 1 .. i, blended like the future one; beyond the
            paper, whose histories are always the clean demonstration). What a policy sees once
            it has passed a point. 0 = the paper's recipe.
        referring_slots: anchors a synthetic referring action may be drawn at; [] = every slot after
            the split (the paper's recipe).
    """

    perturb_prob: float = 0.7
    sigma_m: float = 0.12
    workspace_min: list = field(default_factory=lambda: [0.05, -0.40, 0.02])
    workspace_max: list = field(default_factory=lambda: [0.60, 0.40, 0.55])
    blend_half_window: int = 16
    split_mean: float = 0.25
    split_std: float = 0.3
    gripper_guard_steps: int = 0
    passed_point_prob: float = 0.0
    referring_slots: list = field(default_factory=list)

    def __post_init__(self):
        _check(0.0 <= self.perturb_prob <= 1.0, 'perturb_prob must be in [0, 1]')
        _check(self.sigma_m >= 0, 'sigma_m must be >= 0')
        self.workspace_min = [float(v) for v in self.workspace_min]
        self.workspace_max = [float(v) for v in self.workspace_max]
        _check(len(self.workspace_min) == 3 and len(self.workspace_max) == 3, 'workspace needs 3 values')
        _check(all(a < b for a, b in zip(self.workspace_min, self.workspace_max)), 'empty workspace box')
        _check(self.blend_half_window >= 1, 'blend_half_window must be >= 1')
        _check(self.split_std >= 0, 'split_std must be >= 0')
        _check(self.gripper_guard_steps >= 0, 'gripper_guard_steps must be >= 0')
        _check(0.0 <= self.passed_point_prob <= 1.0, 'passed_point_prob must be in [0, 1]')
        self.referring_slots = sorted({int(k) for k in self.referring_slots})
        _check(all(k >= 1 for k in self.referring_slots), 'referring_slots must be >= 1')


@dataclass
class TrainConfig:
    """Optimisation.

    Args:
        steps: optimiser steps.
        batch_size: samples per step.
        lr: peak AdamW learning rate (the paper's 1e-4 suits GPU budgets; minutes of CPU training need more).
        betas: AdamW betas.
        eps: AdamW epsilon.
        weight_decay: AdamW weight decay.
        warmup_steps: linear warm-up steps, followed by a cosine decay to 0 at `steps`.
        ema_decay: maximum decay of the weight EMA used for inference.
        alpha: weight of the diffusion MSE terms against the TPP cross-entropy.
        gamma: weight of the LDH MSE against the GDH MSE.
        grad_clip: max global gradient norm (0 disables clipping).
        seed: seed of every random generator.
        log_every: steps between loss log lines.
        checkpoint_every: steps between checkpoints (a final one is always written).
        num_threads: torch intra-op threads (1 is fastest for these small ops on a busy CPU).
    """

    steps: int = 6000
    batch_size: int = 64
    lr: float = 1e-3
    betas: list = field(default_factory=lambda: [0.95, 0.999])
    eps: float = 1e-8
    weight_decay: float = 1e-6
    warmup_steps: int = 500
    ema_decay: float = 0.999
    alpha: float = 1.0
    gamma: float = 1.0
    grad_clip: float = 1.0
    seed: int = 0
    log_every: int = 50
    checkpoint_every: int = 1000
    num_threads: int = 1

    def __post_init__(self):
        _check(self.steps >= 1 and self.batch_size >= 1, 'steps and batch_size must be >= 1')
        _check(self.lr > 0 and self.eps > 0, 'lr and eps must be > 0')
        self.betas = [float(b) for b in self.betas]
        _check(len(self.betas) == 2 and all(0 <= b < 1 for b in self.betas), 'bad betas')
        _check(self.warmup_steps >= 0, 'warmup_steps must be >= 0')
        _check(0.0 <= self.ema_decay < 1.0, 'ema_decay must be in [0, 1)')
        _check(self.log_every >= 1 and self.checkpoint_every >= 1, 'intervals must be >= 1')
        _check(self.num_threads >= 1, 'num_threads must be >= 1')


LABELS = ('measured', 'commanded')
SCALARS = ('normalization', 'labels')  # top-level keys that are not sections
SECTIONS = {
    'trajectory': TrajectoryConfig,
    'encoder': EncoderConfig,
    'global_head': GlobalHeadConfig,
    'local_head': LocalHeadConfig,
    'slot_transformer': SlotTransformerConfig,
    'diffusion': DiffusionConfig,
    'recipe': RecipeConfig,
    'train': TrainConfig,
}


@dataclass
class RevConfig:
    """Everything a ReV model, its training and its policy need; a task overrides part of it with a
    smaller YAML merged on top (`RevConfig.from_yaml(path, overrides)`).

    Args:
        trajectory: trajectory lengths N1, N2 and control period.
        encoder: observation encoder.
        global_head: GDH transformer.
        local_head: LDH transformer.
        slot_transformer: TPP transformer.
        diffusion: noise schedule and sampler.
        recipe: data recipe (perturbation, blending, split index).
        train: optimisation.
        normalization: action normalisation, 'minmax' (to [-1, 1]) or 'meanstd'.
        labels: what the action labels of the demonstrations are: 'measured' (forward
            kinematics of the recorded joint states, which lag the commands through the servo)
            or 'commanded' (the tcp targets the demonstrator streamed, /rev/target_pose in the
            bag). With 'commanded' the policy's proprioception is its own last commanded
            anchor, as in training.
    """

    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    global_head: GlobalHeadConfig = field(default_factory=GlobalHeadConfig)
    local_head: LocalHeadConfig = field(default_factory=LocalHeadConfig)
    slot_transformer: SlotTransformerConfig = field(default_factory=SlotTransformerConfig)
    diffusion: DiffusionConfig = field(default_factory=DiffusionConfig)
    recipe: RecipeConfig = field(default_factory=RecipeConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    normalization: str = 'minmax'
    labels: str = 'measured'

    def __post_init__(self):
        _check(self.normalization in NORMALIZATIONS, f'normalization must be one of {NORMALIZATIONS}')
        _check(self.labels in LABELS, f'labels must be one of {LABELS}, got {self.labels!r}')

    def to_dict(self) -> dict:
        """Plain nested dict (JSON/YAML ready)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> 'RevConfig':
        """Build from a nested dict; unknown keys raise ValueError, missing keys take defaults."""
        data = dict(data or {})
        unknown = set(data) - set(SECTIONS) - set(SCALARS)
        _check(not unknown, f'unknown RevConfig keys: {sorted(unknown)}')
        kwargs = {}
        for name, section_cls in SECTIONS.items():
            values = dict(data.get(name) or {})
            allowed = {f.name for f in dataclasses.fields(section_cls)}
            bad = set(values) - allowed
            _check(not bad, f'unknown keys in {name}: {sorted(bad)}')
            kwargs[name] = section_cls(**values)
        kwargs.update({key: data[key] for key in SCALARS if key in data})
        return cls(**kwargs)

    @classmethod
    def from_yaml(cls, path: str | Path, overrides: str | Path | None = None) -> 'RevConfig':
        """Load a YAML file, optionally deep-merged with a smaller override YAML."""
        data = yaml.safe_load(Path(path).read_text()) or {}
        return cls.from_dict(merge_overrides(data, overrides) if overrides is not None else data)

    def with_overrides(self, overrides: str | Path) -> 'RevConfig':
        """This config with an override YAML merged as from_yaml merges it."""
        return type(self).from_dict(merge_overrides(self.to_dict(), overrides))


def merge_overrides(data: dict, overrides: str | Path) -> dict:
    """`data` (a config as a dict) with the override YAML merged in place: a section of the
    override updates the same section key by key, any other value replaces."""
    for key, value in (yaml.safe_load(Path(overrides).read_text()) or {}).items():
        if isinstance(value, dict):
            data.setdefault(key, {}).update(value)
        else:
            data[key] = value
    return data
