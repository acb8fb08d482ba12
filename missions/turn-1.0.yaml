name: turn-1.0
description: Turn on the spot at 1.0 rad/s, counter-clockwise then clockwise.
kind: velocity
robot: a1
segments:
  - {name: settle, duration: 1}
  - {name: ccw, duration: 6, omega: 1.0, ramp: 1}
  - {name: cw, duration: 6, omega: -1.0, ramp: 2}
  - {name: stop, duration: 2, ramp: 1}
