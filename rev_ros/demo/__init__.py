"""The `rev demo` main job: an unsteered roll-out, then the nodes over DDS steered through a point
the unsteered path misses (a planner stand-in), a video and a plot of both paths."""
