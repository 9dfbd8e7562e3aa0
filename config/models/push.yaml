# push override of config/models/rev.yaml (merged on top by `rev train --config-overrides`):
# the full 128x128 camera frame, as for lift and pick_place (the block covers about 6x6 px).
encoder:
  image_size: 128
train:
  steps: 6000
# Action labels are the commanded tcp targets recorded in the bags (/rev/target_pose), not the
# measured path: the servo makes the measured tcp lag the targets by 2-5 cm, and a policy that
# learned the measured path and streamed it as targets lagged twice (its gripper closed 4 cm
# higher over the cube than the expert's).
labels: commanded
