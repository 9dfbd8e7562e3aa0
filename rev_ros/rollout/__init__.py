"""The fast in-process closed loop: the same PolicyController and ArmServo as the nodes,
stepping the PyBullet world directly (used by `rev record-demos`, `rev eval`, benchmarks)."""
