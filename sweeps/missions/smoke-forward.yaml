name: smoke-forward
description: >
  A short trot forward for quick sweeps (tests, benchmarks): a shortened start-up (1.2 s),
  then 1.7 s of trotting up to 0.2 m/s and back to rest. 2.9 s of robot time.
kind: velocity
robot: a1
controller: {t_limp: 0.1, t_stand: 0.8, t_hold: 0.3}
segments:
  - {name: settle, duration: 0.3}
  - {name: forward, duration: 0.9, vx: 0.2, ramp: 0.4}
  - {name: stop, duration: 0.5, ramp: 0.4}
expect:
  fell: 0
  velocity.forward.vx.abs_error: 0.1   # a 0.9 s segment: its steady state is 0.45 s long
  velocity.forward.vy.abs_error: 0.05
  velocity.forward.omega.abs_error: 0.1
