name: smoke-forward
description: >
  A short trot forward for quick sweeps (tests, benchmarks): a shortened start-up, then
  1.8 s of trotting up to 0.3 m/s and back. 3.3 s of robot time.
kind: velocity
robot: a1
controller: {t_limp: 0.2, t_stand: 1.0, t_hold: 0.3}
segments:
  - {name: settle, duration: 0.4}
  - {name: forward, duration: 1.1, vx: 0.3, ramp: 0.6}
  - {name: stop, duration: 0.3}
expect:
  fell: 0
  velocity.forward.vy.abs_error: 0.05
  velocity.forward.omega.abs_error: 0.1
