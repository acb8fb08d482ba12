"""Can the robot follow this reference? Checked before running, against the robot's limits.

The reference's own body-frame command (U = B⁻¹ Ẋ_ref, the tracker's feed-forward) and its
acceleration are compared with the robot's command limits along the whole path. A mission
that asks for more is refused (exit 2) with the place (time and arc length) and the amount,
instead of letting the tracker's saturation silently ruin the tracking.
"""

from __future__ import annotations

from math import hypot

from trotcli.control.tracker import Tracker
from trotcli.yamlfile import Section

DT = 0.02  # s, sampling of the check


def rear_hip_midpoint(robot) -> tuple[float, float]:
    """Point C of the paper: midway between the rear hips, trunk frame (m)."""
    rr, rl = robot.legs[2].hip, robot.legs[3].hip
    return 0.5 * (rr[0] + rl[0]), 0.5 * (rr[1] + rl[1])


def make_tracker(mission) -> Tracker:
    cx, cy = rear_hip_midpoint(mission.robot)
    cfg = mission.tracker
    lim = mission.robot.limits
    return Tracker((cx + cfg.c[0], cy + cfg.c[1]), cfg.K, (lim.vx, lim.vy, lim.omega))


def exceedances(mission) -> list[tuple[str, float, float, float, float]]:
    """Worst violation per quantity: (name, value, limit, t, arc length). Empty if feasible."""
    ref = mission.reference
    tracker = make_tracker(mission)
    lim = mission.robot.limits
    bounds = {
        "vx": (lim.vx, "m/s"),
        "vy": (lim.vy, "m/s"),
        "omega": (lim.omega, "rad/s"),
        "acceleration": (lim.accel, "m/s^2"),
    }
    worst: dict[str, tuple[float, float, float]] = {}
    n = max(2, int(ref.duration / DT) + 1)
    arc = 0.0
    prev = None
    for k in range(n):
        t = ref.duration * k / (n - 1)
        x, y, th, xd, yd, thd = ref.at(t)
        u = tracker.b_inverse(th, xd, yd, thd)
        vals = {"vx": abs(u[0]), "vy": abs(u[1]), "omega": abs(u[2])}
        if prev is not None:
            dt = t - prev[0]
            arc += hypot(x - prev[1], y - prev[2])
            vals["acceleration"] = hypot(xd - prev[3], yd - prev[4]) / dt
        prev = (t, x, y, xd, yd)
        for name, v in vals.items():
            m = bounds[name][0]
            if v > m * (1 + 1e-6) and v - m > worst.get(name, (0.0,))[0]:
                worst[name] = (v - m, t, arc)
    return [
        (name, bounds[name][0] + over, bounds[name][0], t, s)
        for name, (over, t, s) in worst.items()
    ]


def peak_commands(mission) -> tuple[float, float, float]:
    """Largest |vx|, |vy|, |ω| the reference's feed-forward asks for along the whole path."""
    tracker = make_tracker(mission)
    peaks = [0.0, 0.0, 0.0]
    for _, _, _, th, xd, yd, thd in mission.reference.sample(DT):
        u = tracker.b_inverse(th, xd, yd, thd)
        for i in range(3):
            peaks[i] = max(peaks[i], abs(u[i]))
    return peaks[0], peaks[1], peaks[2]


def check_feasible(mission, top: Section) -> None:
    """Raise an InputError naming the mission's path field if the reference is infeasible."""
    problems = exceedances(mission)
    if not problems:
        return
    name, value, limit, t, s = max(problems, key=lambda p: p[1] / p[2])
    unit = {"omega": "rad/s", "acceleration": "m/s^2"}.get(name, "m/s")
    key = "curve" if mission.kind == "curve" else "speed"
    others = (
        f" (also: {', '.join(p[0] for p in problems if p[0] != name)})" if len(problems) > 1 else ""
    )
    raise top.error(
        key,
        f"infeasible: the reference needs |{name}| = {value:.3f} {unit} at t = {t:.2f} s "
        f"(arc length {s:.2f} m), {value - limit:.3f} {unit} over the {mission.robot.name} "
        f"limit {limit:g} {unit}{others}; slow the path down or make it gentler",
    )
