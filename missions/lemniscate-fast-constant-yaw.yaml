name: lemniscate-fast-constant-yaw
description: The paper's lemniscate at t_f = 60 s with the heading held at pi/2.
kind: curve
robot: a1
curve: {type: lemniscate, center: [-2, 0], size: 2, period: 60}
yaw: 1.5707963267948966
tracker: {K: 3, c: [0.05, 0]}
expect:           # the paper's band (±0.05)
  fell: 0
  tracking.x.max: 0.05
  tracking.y.max: 0.05
  tracking.yaw.max: 0.05
  tracking.y.rms: 0.007
