"""Velocity scripts: a list of segments, each holding (or ramping to) a body-frame command.

The command U(t) a script gives is rate-limited, as a velocity smoother does on any robot
stack: a change of (vx, vy) faster than the robot's ``command_limits.accel`` (m/s², on the
vector) or of omega faster than ``command_limits.alpha`` (rad/s²) becomes a linear ramp at the
limit (:func:`limit_rates`). It is worked out once, when the mission loads, as the segments'
effective ramps, so validate, run, check and the analysis all see the same U.
"""

from __future__ import annotations

import bisect
import dataclasses
from dataclasses import dataclass
from math import hypot

_ZERO = (0.0, 0.0, 0.0)
_AXES = (("vx", "m/s"), ("vy", "m/s"), ("omega", "rad/s"))


@dataclass(frozen=True)
class Segment:
    name: str
    start: float  # s, mission time
    duration: float  # s
    u: tuple[float, float, float]  # (vx m/s, vy m/s, omega rad/s), body frame
    ramp: float  # s, linear ramp from u0 at the start (may outlast the segment: see limit_rates)
    line: int = 0  # where the segment is in the mission file
    # the command where the ramp starts: where the previous segment left U (None: its u, as
    # in logs written before the rate limit)
    u0: tuple[float, float, float] | None = None

    @property
    def end(self) -> float:
        return self.start + self.duration

    @property
    def held(self) -> tuple[float, float]:
        """The part of the segment where the command is constant (after the ramp; empty when
        the ramp outlasts the segment)."""
        return self.start + self.ramp, self.end

    @property
    def steady(self) -> tuple[float, float]:
        """Steady-state window: the second half of the held part."""
        a, b = self.held
        return 0.5 * (a + b), b


class VelocityScript:
    """U(t) for a velocity mission: piecewise constant with linear ramps."""

    def __init__(self, segments: list[Segment]):
        self.segments = segments
        self._starts = [s.start for s in segments]
        self.duration = segments[-1].end if segments else 0.0

    def segment_at(self, t: float) -> int:
        i = bisect.bisect_right(self._starts, t) - 1
        return min(max(i, 0), len(self.segments) - 1)

    def command(self, t: float) -> tuple[float, float, float]:
        """Body-frame command (vx, vy, omega) at mission time t (s)."""
        i = self.segment_at(t)
        seg = self.segments[i]
        if seg.ramp > 0.0 and t < seg.start + seg.ramp:
            prev = seg.u0 if seg.u0 is not None else (self.segments[i - 1].u if i > 0 else _ZERO)
            s = max(0.0, (t - seg.start) / seg.ramp)
            return tuple(a + s * (b - a) for a, b in zip(prev, seg.u, strict=True))
        return seg.u


def limit_rates(
    segments: list[Segment], accel: float, alpha: float
) -> tuple[list[Segment], list[tuple[int, str]]]:
    """The segments with each ramp made long enough for the rate limits, and what changed.

    A segment's ramp runs from where U is when it starts (u0) to its command, over the longer
    of the ramp it asks for and the time the limits need: |Δ(vx, vy)| / ``accel`` and
    |Δomega| / ``alpha``. All three axes ramp together, so the command keeps its direction (an
    arc keeps its radius). A ramp may outlast its segment: the next one then starts from where
    U got to. Returns the new segments and (index, message) for each one that changed.
    """
    out: list[Segment] = []
    notes: list[tuple[int, str]] = []
    u0 = _ZERO  # a script starts from rest: the robot trots in place at mission time 0
    for i, seg in enumerate(segments):
        d = [b - a for a, b in zip(u0, seg.u, strict=True)]
        t_lin, t_ang = hypot(d[0], d[1]) / accel, abs(d[2]) / alpha
        need = max(t_lin, t_ang)
        ramp = seg.ramp
        if need > ramp * (1.0 + 1e-9) + 1e-12:  # ramps exactly at the limit are fine
            ramp = need
            notes.append((i, _note(seg, u0, d, need, t_lin >= t_ang, accel, alpha)))
        out.append(dataclasses.replace(seg, ramp=ramp, u0=u0))
        if ramp <= seg.duration:
            u0 = seg.u
        else:
            f = seg.duration / ramp
            u0 = tuple(a + f * (b - a) for a, b in zip(u0, seg.u, strict=True))
    return out, notes


def _note(seg: Segment, u0, d, need: float, linear: bool, accel: float, alpha: float) -> str:
    change = ", ".join(
        f"{name} {a:g} -> {b:g} {unit}"
        for (name, unit), a, b, dd in zip(_AXES, u0, seg.u, d, strict=True)
        if abs(dd) > 0.0
    )
    asked = f"a {seg.ramp:g} s ramp" if seg.ramp > 0 else "a step"
    if linear:
        limit = f"command_limits.accel {accel:g} m/s^2"
    else:
        limit = f"command_limits.alpha {alpha:g} rad/s^2"
    text = (
        f"{asked} ({change}) is faster than the robot can follow ({limit}): "
        f"U ramps over {need:.2f} s instead"
    )
    if need > seg.duration:
        f = seg.duration / need
        got = ", ".join(
            f"{name} {a + f * dd:.2f} {unit}"
            for (name, unit), a, dd in zip(_AXES, u0, d, strict=True)
            if abs(dd) > 0.0
        )
        text += (
            f", longer than the segment ({seg.duration:g} s): U gets to {got} and the "
            f"segment has no steady state"
        )
    return text
