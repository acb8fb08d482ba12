"""Can the robot follow this reference? Checked before running, against the robot's limits.

The reference's own body-frame command (U = B⁻¹ Ẋ_ref, the tracker's feed-forward) and its
acceleration are compared with the robot's command limits along the whole path. A mission
that asks for more is refused (exit 2) with the place (time and arc length) and the amount,
instead of letting the tracker's saturation silently ruin the tracking.
"""

from __future__ import annotations

from math import ceil, floor, hypot, inf, isfinite

from trotcli.control.tracker import Tracker
from trotcli.yamlfile import Section

DT = 0.02  # s, sampling of the check
MAX_SAMPLES = 100_000  # what one check may cost: about half a second


def rear_hip_midpoint(robot) -> tuple[float, float]:
    """Point C of the paper: midway between the rear hips, trunk frame (m)."""
    rr, rl = robot.legs[2].hip, robot.legs[3].hip
    return 0.5 * (rr[0] + rl[0]), 0.5 * (rr[1] + rl[1])


def make_tracker(mission) -> Tracker:
    cx, cy = rear_hip_midpoint(mission.robot)
    cfg = mission.tracker
    lim = mission.robot.limits
    return Tracker((cx + cfg.c[0], cy + cfg.c[1]), cfg.K, (lim.vx, lim.vy, lim.omega))


def sample_times(ref) -> tuple[list[float], dict[int, int]]:
    """Mission times (s) at which to check ``ref``, at most about MAX_SAMPLES of them, and the
    whole laps skipped before some of them ({index: laps}).

    A short reference is sampled every DT. A long one that repeats (laps of a curve) is
    sampled every DT over the soft start and one whole lap, and over one lap and the soft stop
    at the end: in between, at the same speed, every lap asks for exactly what the first did.
    A long one that does not (waypoints) is sampled every DT over both soft ramps and more
    coarsely in between, where the speed is constant and the corners were sized to the limits.
    """
    T = ref.duration
    n = max(2, int(T / DT) + 1)
    if n <= MAX_SAMPLES:
        return [T * k / (n - 1) for k in range(n)], {}
    lap = ref.path.lap
    head = ref.ramp + (lap if lap else 1.0)
    if lap:
        per_lap = ceil(lap / DT)
        dt = lap / per_lap
        j1 = ceil(head / dt)  # the first window ends here: the soft start and a whole lap
        j_last = floor(T / dt)
        laps = (j_last - 2 * j1) // per_lap  # whole laps between the two windows
        if laps >= 1:
            first = [j * dt for j in range(j1 + 1)]
            j2 = j1 + laps * per_lap
            rest = [j * dt for j in range(j2 + 1, j_last + 1)]
            if T - rest[-1] > 1e-9 * T:
                rest.append(T)
            return [*first, *rest], {len(first): laps}
    m = max(1, int(head / DT))
    middle = max(1, int(MAX_SAMPLES - 2 * m))
    times = [head * k / m for k in range(m)]
    times += [head + (T - 2 * head) * k / middle for k in range(middle)]
    times += [T - head + head * k / m for k in range(m + 1)]
    return times, {}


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
    times, skips = sample_times(ref)
    arcs: list[float] = []  # arc length at each sample (m)
    arc = 0.0
    prev = None
    for k, t in enumerate(times):
        x, y, th, xd, yd, thd = ref.at(t)
        if k in skips:  # whole laps left out: the path is where it was, a lap per lap later
            laps, per_lap = skips[k], round(ref.path.lap / (times[1] - times[0]))
            arc += laps * (arcs[k - 1] - arcs[k - 1 - per_lap])
            prev = (prev[0] + laps * ref.path.lap, *prev[1:])
        u = tracker.b_inverse(th, xd, yd, thd)
        vals = {"vx": abs(u[0]), "vy": abs(u[1]), "omega": abs(u[2])}
        if prev is not None:
            dt = t - prev[0]
            arc += hypot(x - prev[1], y - prev[2])
            vals["acceleration"] = hypot(xd - prev[3], yd - prev[4]) / dt
        arcs.append(arc)
        prev = (t, x, y, xd, yd)
        for name, v in vals.items():
            if not isfinite(v):  # an overflow is as far over any limit as it gets
                v = inf
            m = bounds[name][0]
            # the first place of the worst (a later lap equal to rounding does not move it)
            if v > m * (1 + 1e-6) and v - m > worst.get(name, (0.0,))[0] * (1 + 1e-9):
                worst[name] = (v - m, t, arc)
    return [
        (name, bounds[name][0] + over, bounds[name][0], t, s)
        for name, (over, t, s) in worst.items()
    ]


def peak_commands(mission) -> tuple[float, float, float]:
    """Largest |vx|, |vy|, |ω| the reference's feed-forward asks for along the whole path."""
    tracker = make_tracker(mission)
    peaks = [0.0, 0.0, 0.0]
    for t in sample_times(mission.reference)[0]:
        _, _, th, xd, yd, thd = mission.reference.at(t)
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
