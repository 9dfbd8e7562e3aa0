# pick_place with multi-scale keypoints (merged on top of rev.yaml by `rev train --config-overrides`):
# the full 128 px frame as in pick_place.yaml, plus spatial-softmax keypoints from the first two
# conv layers (64 x 64 and 32 x 32 maps) next to the last one's 16 x 16. At 7 mm per pixel on the
# table, a 16 x 16 grid cell is 5.6 cm; the failed grasps of the 16 x 16-only encoder were 1-2 cm
# off along the finger axis.
encoder:
  image_size: 128
  extra_keypoint_layers: [0, 1]
train:
  steps: 8000
