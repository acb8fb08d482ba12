name: paper-fig4a
description: >
  Command following with vx and omega together, as in Fig. 4a of Bhounsule & Yang (2023):
  the robot drives like a differential-drive car, forward speed and turn rate changing
  step by step.
kind: velocity
robot: a1
segments:
  - {name: settle, duration: 1}
  - {name: forward, duration: 4, vx: 0.4, ramp: 1}
  - {name: left-arc, duration: 5, vx: 0.4, omega: 0.5, ramp: 1}
  - {name: right-arc, duration: 5, vx: 0.3, omega: -0.5, ramp: 1}
  - {name: fast-arc, duration: 5, vx: 0.6, omega: 0.3, ramp: 1}
  - {name: pivot, duration: 4, omega: -0.8, ramp: 1}
  - {name: stop, duration: 2, ramp: 1}
