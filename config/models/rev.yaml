# ReV model, recipe and training defaults; mirrors rev_core.config.RevConfig field for field
# (test_core_config checks it). Per-task overrides: a smaller YAML merged on top
# (RevConfig.from_yaml(path, overrides)).
trajectory:            # N = (n1 - 1) * (n2 - 1) + 1 = 121 fine actions
  n1: 16               # anchors (GDH sequence length)
  n2: 9                # fine actions per segment incl. both anchors
  dt: 0.03333333333333333  # control period, s (30 Hz)
encoder:
  type: rgb            # rgb (CNN on the colour image) | points (DP3-style cloud) | state (diagnostic)
  image_size: 64       # model input side, px
  channels: [8, 16, 32, 32]   # conv widths; last = spatial-softmax keypoints
  extra_keypoint_layers: []   # earlier conv layers that also give keypoints (finer grids), e.g. [0]
  proprio_hidden: 64
  feature_dim: 128
  num_points: 512      # points: cloud size M
  crop_min: [0.0, -0.4, 0.0]   # points: workspace box in base_link, m
  crop_max: [0.6, 0.4, 0.4]
  table_z: 0.0         # points: table-top height, m (the plane is removed)
  table_margin_m: 0.004
  sampling: voxel      # points: voxel (grid + seeded random) | fps (grid + farthest point)
  voxel_m: 0.005
  use_color: false     # points: append rgb per point
  point_widths: [64, 128, 256]  # points: per-point MLP (Linear + LayerNorm + ReLU each)
  point_feature: 64    # points: max-pooled feature after the projection
  point_jitter_m: 0.0  # points: Gaussian noise on training points, m
  state_dim: 10        # state: object position (3) + quaternion (4) + goal position (3)
global_head:
  width: 128
  layers: 2
  heads: 4
  ff_mult: 2
  dropout: 0.0
local_head:
  width: 128
  layers: 2
  heads: 4
  ff_mult: 2
  dropout: 0.0
  residual_scale: 10.0     # LDH denoises (segment - chord) * scale; 0 = the segment itself
slot_transformer:
  width: 64
  layers: 2
  heads: 4
  ff_mult: 2
  dropout: 0.0
  slot_pe: sinusoidal  # or learned
  gripper_guard: [4, 3]  # inference: slots TPP leaves free before / from a planned gripper change ([0, 0] = paper)
diffusion:
  train_steps: 100
  ddim_steps: 10
  schedule: squaredcos     # or linear
  prediction: sample       # heads regress x0 (or epsilon)
  inpaint_context: clean   # known entries enter z_t clean (or noised to the step level)
  clip_sample: 5.0
recipe:
  perturb_prob: 0.7        # share of samples with a synthetic referring action
  sigma_m: 0.12            # Gaussian perturbation of the anchor translation, m
  workspace_min: [0.05, -0.40, 0.02]   # clip box of perturbed points, m (base_link)
  workspace_max: [0.60, 0.40, 0.55]
  blend_half_window: 16    # fine steps blended on each side (7th-order smoothstep)
  split_mean: 0.25         # history/future split i ~ N(mean * n1, std * n1)
  split_std: 0.3
  gripper_guard_steps: 0   # fine steps around a gripper change no blend window reaches (0 = paper)
  passed_point_prob: 0.0   # share of samples whose history already passed a synthetic referring action (0 = paper)
  referring_slots: []      # anchors a synthetic referring action may be drawn at ([] = every slot after the split: paper)
train:
  steps: 6000
  batch_size: 64
  lr: 0.001                # 1e-4 in the paper (GPU); higher for minutes of CPU training
  betas: [0.95, 0.999]
  eps: 1.0e-8
  weight_decay: 1.0e-6
  warmup_steps: 500
  ema_decay: 0.999
  alpha: 1.0               # L = CCE + alpha * (MSE_GDH + gamma * MSE_LDH)
  gamma: 1.0
  grad_clip: 1.0
  seed: 0
  log_every: 50
  checkpoint_every: 1000
  num_threads: 1            # torch threads; 1 beat 2 on the shared 2-core box
normalization: minmax      # or meanstd
labels: measured           # action labels: measured (FK of the joint states) or commanded (the bag's /rev/target_pose)
