"""Opening the log of one run: where it goes, and what a reader needs to make sense of it."""

from __future__ import annotations

import dataclasses
import datetime as dt
import re
from pathlib import Path

from trotcli.log.writer import LogWriter
from trotcli.mission.feasibility import make_tracker


def log_path(out_dir: Path, mission_name: str, now: dt.datetime | None = None) -> Path:
    """``OUT/YYYYmmdd-HHMMSS-<mission>.mcap``, with a counter if that name is taken."""
    now = now or dt.datetime.now()
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", mission_name) or "mission"
    base = out_dir / f"{now:%Y%m%d-%H%M%S}-{safe}"
    path, n = Path(f"{base}.mcap"), 1
    while path.exists():
        path, n = Path(f"{base}-{n}.mcap"), n + 1
    return path


def run_config(mission, t_zero: float) -> dict:
    """Everything needed to interpret (and replay) the run: resolved robot and mission."""
    m = {
        "name": mission.name,
        "kind": mission.kind,
        "duration": mission.duration,
        "t_zero": t_zero,  # s of robot time at which mission time is 0
    }
    if mission.script is not None:
        m["segments"] = [dataclasses.asdict(s) for s in mission.script.segments]
    if mission.tracker is not None:
        m["tracker"] = dataclasses.asdict(mission.tracker)
        m["frame"] = mission.frame
        # tracked point from the trunk origin (body frame), to rebuild X from pos and yaw
        tr = make_tracker(mission)
        m["tracked_point"] = [tr.ox, tr.oy]
    return {"robot": dataclasses.asdict(mission.robot), "mission": m}


def open_run_log(
    path: Path, mission, *, t_zero: float, backend: str, seed: int, **metadata
) -> LogWriter:
    path.parent.mkdir(parents=True, exist_ok=True)
    return LogWriter(
        path,
        tf_rate=50.0,  # plenty for a viewer; 100 Hz costs ~0.6 MB/min more
        robot=mission.robot,
        mission_path=mission.path,
        mission_text=mission.text,
        config=run_config(mission, t_zero),
        metadata={
            "mission": mission.name,
            "kind": mission.kind,
            "backend": backend,
            "seed": seed,
            **metadata,
        },
    )
