name: lemniscate-fast
description: The paper's lemniscate at t_f = 60 s (the authors' code), yaw tangent to the path.
kind: curve
robot: a1
curve: {type: lemniscate, center: [-2, 0], size: 2, period: 60}
yaw: tangent
tracker: {K: 3, c: [0.05, 0]}
expect:           # the paper's band (±0.05)
  fell: 0
  tracking.x.max: 0.05
  tracking.y.max: 0.05
  tracking.yaw.max: 0.05
  tracking.y.rms: 0.005
