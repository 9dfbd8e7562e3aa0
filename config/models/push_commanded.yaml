# push with commanded action labels (the bags' /rev/target_pose), 5000 steps: the recipe of
# pick_place and lift applied to push. Used for push's dp_concat baseline, which on push's own
# measured-label recipe reached only 0-10% plain (README, "Attempts"); ReV's bundled push
# checkpoint keeps config/models/push.yaml (this recipe tied it: README).
encoder:
  image_size: 128
train:
  steps: 5000
slot_transformer:
  gripper_guard: [0, 0]
labels: commanded
