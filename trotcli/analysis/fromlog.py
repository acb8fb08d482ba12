"""Turn a log (trotcli.log.LogData) into the arrays the metrics take."""

from __future__ import annotations

import contextlib
import dataclasses
import json

import numpy as np

from trotcli.analysis.metrics import RunData
from trotcli.mission.velocity import Segment


def yaw_from_quat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


# The tick fields run_data reads: `trot analyze` decodes only these (a 1-hour log's every
# field would take 1.7 GB as float64).
TICK_FIELDS = ("t", "pos", "quat", "vel", "gyro", "u", "track_ref")


def status_of(events) -> str:
    """How the run ended, as its events say: ``fell``, ``tripped`` (the safety layer
    stopped it), ``aborted`` (a signal or a failure stopped it), ``done``; ``incomplete``
    when no event says (a log cut short before its end, or one whose events were lost).
    Being cut short does not change a status the log records (a run killed while damping
    after a trip still tripped): ``LogData.cut_short`` says that, beside the status."""
    status = "incomplete"
    for e in events:
        if e.kind == "fall":
            return "fell"
        if e.kind == "abort" and status != "tripped":
            status = "tripped" if e.text.startswith("safety trip") else "aborted"
        elif e.kind == "end" and status == "incomplete":
            status = "done"
    return status


def run_data(d) -> RunData:
    """RunData of a log (read whole, or with ``read_log(fields=TICK_FIELDS)``): the
    mission-time part (t >= 0) of its ticks."""
    cfg = d.config.get("mission", {})
    t_zero = float(cfg.get("t_zero", 0.0))
    tk = d.ticks
    duration = float(cfg.get("duration", 0.0))
    # the mission part: from mission time 0 to its end (after it, a robot is damped down);
    # ticks come in time order, so it is a slice, and every per-tick column below is a view
    # or one new array (a 1-hour log has 1.8 million ticks: each (n, 3) copy is 43 MB)
    lo, hi = t_zero - 1e-9, t_zero + duration + 1e-9
    if len(tk.t) < 2 or bool(np.all(tk.t[1:] >= tk.t[:-1])):
        sel = slice(int(np.searchsorted(tk.t, lo, "left")), int(np.searchsorted(tk.t, hi, "right")))
    else:
        sel = np.flatnonzero((tk.t >= lo) & (tk.t <= hi))
    t = tk.t[sel] - t_zero
    quat, pos = tk.quat[sel], tk.pos[sel]
    yaw = yaw_from_quat(quat)
    c, s = np.cos(yaw), np.sin(yaw)
    vel = tk.vel[sel]
    gyro = tk.gyro[sel]
    w, x, y, z = quat.T
    v_body = np.empty((len(t), 3))
    v_body[:, 0] = c * vel[:, 0] + s * vel[:, 1]
    v_body[:, 1] = -s * vel[:, 0] + c * vel[:, 1]
    # world z of the body angular velocity: third row of R(quat) times the gyro
    v_body[:, 2] = 2 * (x * z - w * y) * gyro[:, 0] + 2 * (y * z + w * x) * gyro[:, 1]
    v_body[:, 2] += (1 - 2 * (x * x + y * y)) * gyro[:, 2]
    if "tracked_point" in cfg:
        ox, oy = cfg["tracked_point"]
        X = np.empty((len(t), 3))
        X[:, 0] = pos[:, 0] + c * ox - s * oy
        X[:, 1] = pos[:, 1] + s * ox + c * oy
        X[:, 2] = yaw
    else:
        X = np.full((len(t), 3), np.nan)
    del c, s, w, x, y, z
    known = {f.name for f in dataclasses.fields(Segment)}  # a newer log's extra keys aside
    segments = [
        Segment(**{k: (tuple(v) if k in ("u", "u0") and v is not None else v)
                   for k, v in seg.items() if k in known})
        for seg in cfg.get("segments", [])
    ]  # fmt: skip
    events = [
        {"t": e.t - t_zero, "level": e.level, "text": e.text, "kind": e.kind} for e in d.events
    ]
    period = 1.0 / float(d.config.get("robot", {}).get("controller", {}).get("rate", 500.0))
    loop: dict | None = None
    dropped = 0
    for e in d.events:
        if e.kind == "backend_stats":  # the backend's own counters, logged at the end
            with contextlib.suppress(ValueError, IndexError, AttributeError):
                stats = json.loads(e.text.split(":", 1)[1])
                dropped = sum(int(v) for k, v in stats.items() if k.startswith("dropped_"))
                if "period_median" in stats:  # a wall-clock loop (the UDP backend)
                    loop = stats
    return RunData(
        t=t,
        u=tk.u[sel],
        v_body=v_body,
        X=X,
        X_ref=tk.track_ref[sel],
        xy=pos[:, :2],
        segments=segments,
        status=status_of(d.events),
        events=events,
        loop=loop,
        period=period,
        dropped=dropped,
        duration=duration,
    )
