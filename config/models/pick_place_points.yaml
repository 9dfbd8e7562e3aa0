# pick_place with the paper's observation (merged on top of rev.yaml by `rev train --config-overrides`):
# a 512-point cloud from the depth image (rev_core.pointcloud), cropped to the workspace box
# with the table plane removed, DP3-style per-point MLP. The per-point MLP is narrowed from
# DP3's [64, 128, 256] (59k parameters) to [32, 64, 128] (19k): on one CPU core the wide one
# ran a batch-64 step in 0.84 s of encoder alone against 0.26 s (measured, see TRAINING.md).
encoder:
  type: points
  num_points: 512
  point_widths: [32, 64, 128]
  point_feature: 64
  point_jitter_m: 0.002
train:
  # 2500 steps = 45 min at the measured 1.1 s per batch-64 step on the shared 2-core box
  # (load 5: four helpers); a shorter warm-up to match the shorter run.
  steps: 2500
  warmup_steps: 300
