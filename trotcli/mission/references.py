"""Path references X_ref(t) = (x, y, θ) with analytic Ẋ_ref(t), for waypoint tracking.

A reference is a geometric path p(σ) with its own clock σ (s), a yaw rule, and a time warp
σ(t) that soft-starts and soft-stops it: the speed ramps up from rest and back down to rest,
while the path itself is unchanged (only when each point is reached changes).
All positions in m, angles in rad, times in s; the tracked point's pose, in the world.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from math import atan2, cos, hypot, pi, sin, tan

from trotcli.control.quintic import smooth_step
from trotcli.geometry import wrap


class Path:
    """A planar path parameterised by its own time σ in [0, duration]."""

    duration: float
    lap: float | None = None  # s of path time after which the path repeats itself, if it does

    def point(self, s: float) -> tuple[float, float, float, float]:
        """(x, y, dx/dσ, dy/dσ) at path time σ."""
        raise NotImplementedError

    def curvature_heading(self, s: float) -> tuple[float, float]:
        """(heading rad, its rate rad/s) of the tangent at path time σ (analytic)."""
        raise NotImplementedError


@dataclass
class Lemniscate(Path):
    """The paper's eqs. 11-12: x = x0 + a cos τ / (1 + sin²τ), y = y0 + a sin τ cos τ / (...)."""

    x0: float
    y0: float
    a: float
    t_f: float  # s, one lap
    laps: float = 1.0

    @property
    def duration(self) -> float:
        return self.t_f * self.laps

    @property
    def lap(self) -> float:
        return self.t_f

    def point(self, s):
        w = 2.0 * pi / self.t_f
        tau = w * s
        st, ct = sin(tau), cos(tau)
        d = 1.0 + st * st
        a = self.a
        x = self.x0 + a * ct / d
        y = self.y0 + a * st * ct / d
        dx = -a * st * (3.0 - st * st) / (d * d)
        dy = a * ((ct * ct - st * st) * d - 2.0 * st * st * ct * ct) / (d * d)
        return x, y, dx * w, dy * w

    def curvature_heading(self, s):
        # heading rate = (x' y'' - y' x'') / |p'|^2, all derivatives analytic in τ
        w = 2.0 * pi / self.t_f
        tau = w * s
        sn, cs = sin(tau), cos(tau)
        d = 1.0 + sn * sn
        f = sn * (3.0 - sn * sn)
        x1 = -f / (d * d)
        x2 = -(3.0 * (1.0 - sn * sn) * cs * d - 4.0 * sn * cs * f) / (d * d * d)
        h = (cs * cs - sn * sn) * d - 2.0 * sn * sn * cs * cs
        h1 = -4.0 * sn * cs * d - 2.0 * sn * cs * (cs * cs - sn * sn)
        y1 = h / (d * d)
        y2 = (h1 * d - 4.0 * sn * cs * h) / (d * d * d)
        v2 = x1 * x1 + y1 * y1  # the size a cancels
        return atan2(y1, x1), w * (x1 * y2 - y1 * x2) / v2 if v2 > 0 else 0.0


@dataclass
class Circle(Path):
    cx: float
    cy: float
    radius: float
    period: float  # s per lap
    ccw: bool = True
    phase: float = -pi / 2  # rad, where on the circle it starts (default: below the centre)
    laps: float = 1.0

    @property
    def duration(self) -> float:
        return self.period * self.laps

    @property
    def lap(self) -> float:
        return self.period

    def point(self, s):
        w = (2.0 * pi / self.period) * (1.0 if self.ccw else -1.0)
        a = self.phase + w * s
        r = self.radius
        return (self.cx + r * cos(a), self.cy + r * sin(a), -r * w * sin(a), r * w * cos(a))

    def curvature_heading(self, s):
        _, _, dx, dy = self.point(s)
        w = (2.0 * pi / self.period) * (1.0 if self.ccw else -1.0)
        return atan2(dy, dx), w


class Polyline(Path):
    """Straight lines through waypoints at a cruise speed, corners rounded by circular arcs.

    Each corner is a fillet of radius ``r``: tangent to both legs, so the heading is
    continuous and the curvature is finite (1/r). ``r`` is what the caller chose to respect
    the robot's turn-rate and acceleration limits (see `corner_radius`).
    """

    def __init__(self, points: list[tuple[float, float]], speed: float, radius: float):
        self.speed = speed
        self.points = points
        self.radius = radius  # m, of every corner's fillet
        # pieces: ("line", p0, p1) or ("arc", centre, r, a0, sweep), each with the index of
        # the waypoint it belongs to (an arc: its corner; a line: the waypoint it starts at)
        pieces: list[tuple[tuple, int]] = []
        self.cuts = [0.0] * len(points)  # m, how far each corner's fillet starts before it
        start, start_i = points[0], 0
        # waypoints on a straight run: (i, distance from the run's start), until its line is made
        on_run: list[tuple[int, float]] = []
        on_line: dict[int, tuple[int, float]] = {}  # i -> (index in pieces, distance along it)
        for i in range(1, len(points) - 1):
            p0, p1, p2 = points[i - 1], points[i], points[i + 1]
            h0 = atan2(p1[1] - p0[1], p1[0] - p0[0])
            h1 = atan2(p2[1] - p1[1], p2[0] - p1[0])
            turn = wrap(h1 - h0)
            if abs(turn) < 1e-9:  # no corner: the line just goes on
                on_run.append((i, hypot(p1[0] - start[0], p1[1] - start[1])))
                continue
            cut = radius * abs(tan(0.5 * turn))
            self.cuts[i] = cut
            a = (p1[0] - cut * cos(h0), p1[1] - cut * sin(h0))
            b = (p1[0] + cut * cos(h1), p1[1] + cut * sin(h1))
            pieces.append((("line", start, a), start_i))
            on_line.update((j, (len(pieces) - 1, d)) for j, d in on_run)
            on_run = []
            side = 1.0 if turn > 0 else -1.0  # centre to the left for a left turn
            c = (a[0] - side * radius * sin(h0), a[1] + side * radius * cos(h0))
            pieces.append((("arc", c, radius, atan2(a[1] - c[1], a[0] - c[0]), turn), i))
            start, start_i = b, i
        pieces.append((("line", start, points[-1]), start_i))
        on_line.update((j, (len(pieces) - 1, d)) for j, d in on_run)
        self.pieces, self.lengths, owners = [], [], []
        before = []  # arc length where each of `pieces` starts (dropped ones too: length 0)
        total = 0.0
        for pc, owner in pieces:
            if pc[0] == "line":
                length = hypot(pc[2][0] - pc[1][0], pc[2][1] - pc[1][1])
            else:
                length = pc[2] * abs(pc[4])
            before.append(total)
            total += length
            if length > 1e-12:
                self.pieces.append(pc)
                self.lengths.append(length)
                owners.append(owner)
        self.cum = [0.0]
        for length in self.lengths:
            self.cum.append(self.cum[-1] + length)
        self.length = self.cum[-1]
        self.duration = self.length / speed
        # arc length at which the path passes each waypoint (a rounded corner: mid-arc)
        self.waypoint_s = [0.0] * len(points)
        self.waypoint_s[-1] = self.length
        for k, (pc, owner) in enumerate(zip(self.pieces, owners, strict=True)):
            if pc[0] == "arc":
                self.waypoint_s[owner] = self.cum[k] + 0.5 * self.lengths[k]
        for i, (k, d) in on_line.items():  # a waypoint on a straight run lies on its line
            self.waypoint_s[i] = min(before[k] + d, self.length)

    def _locate(self, s: float):
        d = min(max(s * self.speed, 0.0), self.length)
        i = min(bisect.bisect_right(self.cum, d) - 1, len(self.pieces) - 1)
        return self.pieces[i], d - self.cum[i], self.lengths[i]

    def point(self, s):
        pc, u, length = self._locate(s)
        v = self.speed
        if pc[0] == "line":
            (x0, y0), (x1, y1) = pc[1], pc[2]
            ex, ey = (x1 - x0) / length, (y1 - y0) / length
            return x0 + ex * u, y0 + ey * u, ex * v, ey * v
        (cx, cy), r, a0, sweep = pc[1], pc[2], pc[3], pc[4]
        sgn = 1.0 if sweep > 0 else -1.0
        a = a0 + sgn * u / r
        return cx + r * cos(a), cy + r * sin(a), -sgn * v * sin(a), sgn * v * cos(a)

    def curvature_heading(self, s):
        pc, _, _ = self._locate(s)
        _, _, dx, dy = self.point(s)
        rate = 0.0 if pc[0] == "line" else (self.speed / pc[2]) * (1.0 if pc[4] > 0 else -1.0)
        return atan2(dy, dx), rate


def corner_radius(speed: float, omega_max: float, accel_max: float, margin: float = 0.8) -> float:
    """The smallest fillet radius that keeps the turn rate (v/r) and centripetal acceleration
    (v²/r) within ``margin`` of the robot's limits, m."""
    return max(speed / (margin * omega_max), speed * speed / (margin * accel_max))


class Yaw:
    """How θ_ref follows the path: its tangent, a constant, or headings at waypoints."""

    def __init__(
        self, mode: str, value: float = 0.0, headings=None, distances=None, speed: float = 1.0
    ):
        self.mode = mode  # "tangent", "constant" or "waypoints"
        self.value = value
        self.headings = headings or []
        self.distances = distances or []
        self.speed = speed

    def at(self, path: Path, s: float) -> tuple[float, float]:
        """(θ, dθ/dσ) at path time σ."""
        if self.mode == "constant":
            return self.value, 0.0
        if self.mode == "tangent":
            return path.curvature_heading(s)
        # waypoints: smooth (rest-to-rest) turn between consecutive headings, by arc length
        d = s * self.speed
        ds = self.distances
        i = max(0, min(bisect.bisect_right(ds, d) - 1, len(ds) - 2))
        h0, h1 = self.headings[i], self.headings[i + 1]
        span = ds[i + 1] - ds[i]
        if span <= 0:
            return h1, 0.0
        u = (d - ds[i]) / span
        turn = wrap(h1 - h0)
        u_c = min(max(u, 0.0), 1.0)
        rate = 30.0 * u_c * u_c * (1 - u_c) * (1 - u_c)  # derivative of the quintic step
        return wrap(h0 + turn * smooth_step(u_c)), turn * rate * self.speed / span


class Reference:
    """X_ref(t), Ẋ_ref(t) of the tracked point: a path, a yaw rule, a soft start and a frame."""

    def __init__(self, path: Path, yaw: Yaw, soft_start: float = 0.0):
        self.path = path
        self.yaw = yaw
        self.soft_start = soft_start  # as written (a changed path is ramped the same way)
        self.ramp = min(soft_start, path.duration)  # both ramps fit: each eats half its length
        # each ramp's integral of the rest-to-rest speed profile is half its length
        self.duration = path.duration + self.ramp
        self.transform = (0.0, 0.0, 0.0)  # (x, y, θ): path frame -> world

    def warp(self, t: float) -> tuple[float, float]:
        """Path time σ and dσ/dt at mission time t."""
        r, T = self.ramp, self.duration
        if t <= 0.0:
            return 0.0, 0.0
        if t >= T:
            return self.path.duration, 0.0
        if r <= 0.0:
            return t, 1.0
        if t < r:
            u = t / r
            # integral of smooth_step: r (2.5 u^4 - 3 u^5 + u^6)
            return r * u**4 * (2.5 - 3.0 * u + u * u), smooth_step(u)
        if t > T - r:
            u = (T - t) / r
            return self.path.duration - r * u**4 * (2.5 - 3.0 * u + u * u), smooth_step(u)
        return t - 0.5 * r, 1.0

    def at(self, t: float) -> tuple[float, float, float, float, float, float]:
        """(x, y, θ, ẋ, ẏ, θ̇) of the reference at mission time t."""
        s, ds = self.warp(t)
        x, y, dx, dy = self.path.point(s)
        th, dth = self.yaw.at(self.path, s)
        tx, ty, tth = self.transform
        c, sn = cos(tth), sin(tth)
        return (
            tx + c * x - sn * y,
            ty + sn * x + c * y,
            wrap(th + tth),
            (c * dx - sn * dy) * ds,
            (sn * dx + c * dy) * ds,
            dth * ds,
        )

    def anchor(self, pose: tuple[float, float, float]) -> None:
        """Move the reference so that its first pose is ``pose`` (frame: start)."""
        self.transform = (0.0, 0.0, 0.0)
        x0, y0, th0, *_ = self.at(0.0)
        dth = wrap(pose[2] - th0)
        c, s = cos(dth), sin(dth)
        self.transform = (pose[0] - (c * x0 - s * y0), pose[1] - (s * x0 + c * y0), dth)

    def sample(self, dt: float = 0.05, max_points: int = 100_000) -> list[tuple[float, ...]]:
        """The reference at regular times (every ``dt``, or coarser so that a day-long path is
        at most ``max_points``), for drawing."""
        n = min(max(1, int(self.duration / dt)), max_points)
        return [(k * self.duration / n, *self.at(k * self.duration / n)) for k in range(n + 1)]
