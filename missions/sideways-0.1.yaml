name: sideways-0.1
description: Trot sideways, left then right, at 0.1 m/s.
kind: velocity
robot: a1
segments:
  - {name: settle, duration: 1}
  - {name: left, duration: 6, vy: 0.1, ramp: 1}
  - {name: right, duration: 6, vy: -0.1, ramp: 1}
  - {name: stop, duration: 2, ramp: 1}
