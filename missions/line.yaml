name: line
description: Walk a 3 m straight line at 0.4 m/s, starting wherever the robot stands.
kind: curve
robot: a1
curve: {type: line, start: [0, 0], end: [3, 0], speed: 0.4}
yaw: tangent
frame: start
