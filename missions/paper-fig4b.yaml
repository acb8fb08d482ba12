name: paper-fig4b
description: >
  Command following with vx and vy together, as in Fig. 4b of Bhounsule & Yang (2023):
  the robot moves like a puck, forward and sideways at once, heading fixed.
kind: velocity
robot: a1
segments:
  - {name: settle, duration: 1}
  - {name: forward-left, duration: 5, vx: 0.3, vy: 0.1, ramp: 1}
  - {name: forward-right, duration: 5, vx: 0.5, vy: -0.1, ramp: 1}
  - {name: back-left, duration: 5, vx: -0.3, vy: 0.2, ramp: 1}
  - {name: sideways, duration: 4, vy: -0.2, ramp: 1}
  - {name: stop, duration: 2, ramp: 1}
