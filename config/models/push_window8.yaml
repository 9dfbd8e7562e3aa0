# push with a one-anchor blend window (beyond the bundled push recipe; an attempt at a better push):
# config/models/push.yaml plus recipe.blend_half_window 8 fine steps (N2 - 1) instead of 16.
# With 16 the displacement of a synthetic referring action reaches half-way into the
# neighbouring anchors, so a point drawn just before the push start also shifts the push start
# in the training trajectories (a push that would miss the block); with 8 only anchor k moves.
encoder:
  image_size: 128
train:
  steps: 6000
slot_transformer:
  gripper_guard: [0, 0]
recipe:
  blend_half_window: 8
