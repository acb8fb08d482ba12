"""One line that says which disturbances a run had, from its logged config (a plain dict)."""

from __future__ import annotations

from typing import Any

_LEGS = ("FR", "FL", "RR", "RL")


def _g(x: float) -> str:
    return f"{x:g}"


def describe(sim: dict[str, Any] | None) -> str:
    """``"friction 0.4, payload 2 kg at (0, 0, 0) m, ..."``, or "" when none is set. ``sim`` is
    a logged robot's ``sim`` (``dataclasses.asdict`` of SimConfig); old logs have none."""
    if not isinstance(sim, dict):
        return ""
    parts = []
    ff = sim.get("foot_friction")
    if ff:
        if len(set(ff)) == 1:
            parts.append(f"friction {_g(ff[0])}")
        else:
            parts.append(
                "friction " + " ".join(f"{n} {_g(v)}" for n, v in zip(_LEGS, ff, strict=False))
            )
    if sim.get("restitution") is not None:
        parts.append(f"restitution {_g(sim['restitution'])}")
    p = sim.get("payload")
    if p:
        parts.append(f"payload {_g(p['mass'])} kg at ({', '.join(map(_g, p['pos']))}) m")
    m = sim.get("motor")
    if m:
        s = set(m["strength"])
        strength = _g(m["strength"][0]) if len(s) == 1 else f"{_g(min(s))}..{_g(max(s))}"
        parts.append(f"motor strength {strength}, Kp x{_g(m['kp'])}, Kd x{_g(m['kd'])}")
    lat = sim.get("latency")
    if lat:
        parts.append(f"latency command {_g(lat['command_ms'])} ms, state {_g(lat['state_ms'])} ms")
    n = sim.get("noise")
    if n:
        parts.append(
            f"noise q {_g(n['q'])} rad, dq {_g(n['dq'])} rad/s, gyro {_g(n['gyro'])} rad/s, "
            f"orientation {_g(n['orientation'])} rad, velocity {_g(n['velocity'])} m/s, acc "
            f"{_g(n.get('acc', 0.0))} m/s², gyro "
            f"bias ({', '.join(map(_g, n['gyro_bias']))}) rad/s walk {_g(n['gyro_walk'])} "
            "rad/s/√s"
        )
    pu = sim.get("push")
    if pu:
        lo, hi = pu["magnitude"]
        unit = "m/s" if pu["kind"] == "speed" else "N·s"
        mag = _g(lo) if lo == hi else f"{_g(lo)}..{_g(hi)}"
        d = "random direction" if pu["direction"] is None else f"at {_g(pu['direction'])} deg"
        when = (
            f"at t {', '.join(map(_g, pu['at']))} s"
            if pu["at"]
            else f"every {_g(pu['every'])} s from {_g(pu['start'])} s"
        )
        parts.append(f"push {mag} {unit} {d}, {when} after the trot begins")
    t = sim.get("terrain")
    if t:
        bits = []
        if t["slope"]:
            bits.append(f"slope {_g(t['slope'])} deg toward {_g(t['direction'])} deg")
        if t["amplitude"]:
            bits.append(
                f"rough {_g(t['amplitude'])} cm at {_g(t['wavelength'])} m over {_g(t['size'])} m"
            )
        parts.append("terrain " + (", ".join(bits) or "flat"))
    if sim.get("estimated_state"):
        parts.append(f"estimated state ({sim['estimated_state']})")
    return ", ".join(parts)
