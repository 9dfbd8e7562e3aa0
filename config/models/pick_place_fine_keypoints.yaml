# Override of config/models/rev.yaml for pick_place: a finer keypoint map (16x16 instead of
# 8x8 at the 64 px model resolution) so the spatial softmax localises the 4 cm cube better.
encoder:
  channels: [16, 32, 32]
train:
  steps: 9000
