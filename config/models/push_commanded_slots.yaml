# push: commanded labels (config/models/push_commanded.yaml, the pick_place and lift recipe)
# with the referring actions kept out of the push (recipe.referring_slots, as in
# config/models/push_slots.yaml), an attempt at a better push.
encoder:
  image_size: 128
train:
  steps: 5000
slot_transformer:
  gripper_guard: [0, 0]
labels: commanded
recipe:
  referring_slots: [1, 2, 3, 4, 5, 14]
