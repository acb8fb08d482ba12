# A quick sweep for tests and benchmarks: a 2.9 s mission over friction x engine (4 cells).
name: smoke
description: The short trot forward on both engines, on a slippery and a grippy floor.
missions: [missions/smoke-forward.yaml]
engines: [pybullet, mujoco]
axes:
  friction: [0.5, 1.0]
