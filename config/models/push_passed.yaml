# push override with passed referring points in the training histories (rev_core/recipe.py,
# `passed_point_prob`, beyond the paper): half the samples' histories have already been through a
# synthetic referring action, which is what the policy conditions on once it has passed a point.
# Otherwise config/models/push.yaml.
encoder:
  image_size: 128
train:
  steps: 6000
slot_transformer:
  gripper_guard: [0, 0]
recipe:
  passed_point_prob: 0.5
