# push with the referring actions kept out of the push (beyond the bundled push recipe):
# config/models/push.yaml plus recipe.referring_slots. The expert pushes the block over fine steps
# 54-96 (anchors 6.75-12 at N2 = 9); with the 16-step blend window a referring action at
# anchor 6..13 shifts the push start or the push itself in the training trajectory (a push that
# would miss the block). Slots 1-5 blend out before fine step 56 (the weight at the push start,
# step 54, is 0.007 for k = 5) and slot 14 blends in after step 96.
encoder:
  image_size: 128
train:
  steps: 6000
slot_transformer:
  gripper_guard: [0, 0]
recipe:
  referring_slots: [1, 2, 3, 4, 5, 14]
