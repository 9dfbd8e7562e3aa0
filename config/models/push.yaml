# push override of config/models/rev.yaml (merged on top by `rev train --config-overrides`):
# the full 128x128 camera frame, as for lift and pick_place (the block covers about 6x6 px).
encoder:
  image_size: 128
train:
  steps: 5000
# Action labels are the commanded tcp targets recorded in the bags (/rev/target_pose), as for
# pick_place: the measured tcp lags the targets through the servo by 2-5 cm.
labels: commanded
