name: forward-0.5
description: Trot forward at 0.5 m/s (ramped up from rest, held, ramped down).
kind: velocity
robot: a1
segments:
  - {name: settle, duration: 1}
  - {name: ramp-up, duration: 1, vx: 0.5, ramp: true}
  - {name: forward, duration: 6, vx: 0.5}
  - {name: stop, duration: 3, ramp: 1}
