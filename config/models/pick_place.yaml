# pick_place override of config/models/rev.yaml (merged on top by `rev train --config-overrides`):
# the encoder sees the full 128x128 camera frame (no down-sizing), so the 4 cm cube covers
# about 5x5 px and the spatial-softmax keypoint maps are 16x16 instead of 8x8.
encoder:
  image_size: 128
train:
  steps: 5000
# Action labels are the commanded tcp targets recorded in the bags (/rev/target_pose), not the
# measured path: the servo makes the measured tcp lag the targets by 2-5 cm, and a policy that
# learned the measured path and streamed it as targets lagged twice (its gripper closed 4 cm
# higher over the cube than the expert's).
labels: commanded
