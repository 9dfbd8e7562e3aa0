# push override of config/models/rev.yaml (merged on top by `rev train --config-overrides`):
# the full 128x128 camera frame, as for lift and pick_place (the block covers about 6x6 px).
encoder:
  image_size: 128
train:
  steps: 6000
# push closes its fingers at the first anchor, before any contact: there is no grasp for the
# gripper guard to protect, and guarding that change pushed every via point from slot 1-3 to 4
# (via SuR 76% against 87% without the guard, 100 held-out seeds; README).
slot_transformer:
  gripper_guard: [0, 0]
