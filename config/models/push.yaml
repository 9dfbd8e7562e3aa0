# push override of config/models/rev.yaml (merged on top by `rev train --config-overrides`):
# the full 128x128 camera frame, as for lift and pick_place (the block covers about 6x6 px).
encoder:
  image_size: 128
train:
  steps: 6000
