# push, privileged-state DIAGNOSTIC (never bundled): config/models/push.yaml with the camera
# replaced by the simulator's object pose and goal centre (encoder.type: state), to bound what
# the heads reach on push at this training budget.
encoder:
  type: state
  image_size: 128
train:
  steps: 6000
slot_transformer:
  gripper_guard: [0, 0]
