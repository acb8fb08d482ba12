"""Velocity scripts: a list of segments, each holding (or ramping to) a body-frame command."""

from __future__ import annotations

import bisect
from dataclasses import dataclass


@dataclass(frozen=True)
class Segment:
    name: str
    start: float  # s, mission time
    duration: float  # s
    u: tuple[float, float, float]  # (vx m/s, vy m/s, omega rad/s), body frame
    ramp: float  # s, linear ramp from the previous segment's command at the start
    line: int = 0  # where the segment is in the mission file

    @property
    def end(self) -> float:
        return self.start + self.duration

    @property
    def held(self) -> tuple[float, float]:
        """The part of the segment where the command is constant (after the ramp)."""
        return self.start + self.ramp, self.end

    @property
    def steady(self) -> tuple[float, float]:
        """Steady-state window: the second half of the held part."""
        a, b = self.held
        return 0.5 * (a + b), b


class VelocityScript:
    """U(t) for a velocity mission: piecewise constant with optional linear ramps."""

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
            prev = self.segments[i - 1].u if i > 0 else (0.0, 0.0, 0.0)
            s = max(0.0, (t - seg.start) / seg.ramp)
            return tuple(a + s * (b - a) for a, b in zip(prev, seg.u, strict=True))
        return seg.u
