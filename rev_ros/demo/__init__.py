"""The `rev demo` main job: three nodes over DDS, a planner stand-in, a video and a plot."""
