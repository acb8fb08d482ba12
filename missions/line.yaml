name: line
description: Walk a 3 m straight line at 0.4 m/s, starting wherever the robot stands.
kind: curve
robot: a1
curve: {type: line, start: [0, 0], end: [3, 0], speed: 0.4}
yaw: tangent
frame: start
expect:
  fell: 0
  tracking.x.max: 0.025
  tracking.y.max: 0.025
  tracking.yaw.max: 0.025
