name: stand
description: Trot in place with a zero command; measures drift.
kind: velocity
robot: a1
segments:
  - {name: in-place, duration: 10}
