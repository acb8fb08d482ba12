name: stand
description: Trot in place with a zero command; measures drift.
kind: velocity
robot: a1
segments:
  - {name: in-place, duration: 10}
expect:           # the trot core issue's tolerances on every held segment
  fell: 0
  velocity.in-place.vx.abs_error: 0.03
  velocity.in-place.vy.abs_error: 0.03
  velocity.in-place.omega.abs_error: 0.05
