# Which field conditions the paper's missions survive (issue 12): the lemniscate (t_f 90 s,
# varying yaw) and two velocity scripts over friction x payload x command latency, with a
# 0.3 m/s push and the estimated state as axes of their own.
# Run: trot sweep sweeps/robustness.yaml --out logs/robustness
#
# payload.mass, latency.command_ms, push.speed and estimated_state are mission sim: keys
# (README, "Disturbances"). estimated_state: the controller and the tracker see the trunk's pose
# and velocity from the Kalman filter the robot uses without motion capture (kf), or from leg
# odometry, instead of the simulator's truth; the pass criteria stay measured against the truth.
name: robustness
description: >
  The lemniscate within the paper's band (max |e| <= 0.05 m / rad) and the velocity scripts
  within max(0.05 m/s, 10 %) in every cell, with no fall.
missions:
  - path: ../missions/lemniscate.yaml
    mission_expect: false            # its own is half the band; here: the paper's band
    expect:
      tracking.x.max: 0.05
      tracking.y.max: 0.05
      tracking.yaw.max: 0.05
  - ../missions/paper-fig4a.yaml     # their own expect: 0.05 m/s, 10 % of the fast arc
  - ../missions/forward-0.5.yaml
expect: {fell: 0}
engines: [pybullet]
seeds: 1
seed: 0
axes:
  - friction: [0.4, 0.6, 1.0]
    payload.mass: [0, 2.0]           # kg on the trunk
    latency.command_ms: [0, 10]      # the joint command reaches the motors this late
  - push.speed: [0.3]                # m/s velocity kicks on the trunk, every 5 s, any direction
  - estimated_state: [kf, odometry]  # the estimate instead of the truth (exact sensors)
heatmap: {x: friction, y: payload.mass, metric: worst}
