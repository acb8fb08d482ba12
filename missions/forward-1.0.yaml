name: forward-1.0
description: Trot forward at 1.0 m/s (ramped up from rest, held, ramped down).
kind: velocity
robot: a1
segments:
  - {name: settle, duration: 1}
  - {name: ramp-up, duration: 3, vx: 1.0, ramp: true}
  - {name: forward, duration: 6, vx: 1.0}
  - {name: stop, duration: 3, ramp: 1}
