"""A bound on a value nothing measured cannot pass: `trot check` fails it and says why the value
is missing, in its table and its JUnit file."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from trotcli.analysis.metrics import NO_POSE_SOURCE, RunData, compute, flatten, why_unmeasured
from trotcli.mission.velocity import Segment

ROOT = Path(__file__).resolve().parents[1]
MISSION = """kind: velocity
segments:
  - {name: go, duration: 1.0, vx: 0.2, ramp: 0.4}
expect:
  fell: 0
  velocity.drift: 0.05
  timing.period_median: 0.003
  velocity.go.vx.abs_error: 0.1
"""
# (a bound on a segment the ramp fills is refused when the mission loads: tests/test_messages.py)


def test_check_fails_each_unmeasured_bound_and_says_why(tmp_path):
    (tmp_path / "m.yaml").write_text(MISSION)
    junit = tmp_path / "j.xml"
    r = subprocess.run(
        [sys.executable, "-m", "trotcli", "check", str(tmp_path / "m.yaml"), "--out",
         str(tmp_path / "out"), "--junit", str(junit)],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert r.returncode == 1, r.stdout + r.stderr
    rows = {line.split()[1]: line for line in r.stdout.splitlines() if line.startswith("m ")}
    expected = {
        "velocity.drift": "not measured: no held zero command",
        "timing.period_median": "not measured: a simulated loop keeps no wall-clock timing",
    }
    for metric, why in expected.items():
        assert why in rows[metric] and rows[metric].rstrip().endswith("FAIL"), rows[metric]
    assert rows["velocity.go.vx.abs_error"].rstrip().endswith("PASS")
    assert "missing" not in r.stdout
    failures = {
        f.get("message")
        for f in ET.parse(junit).iter("failure")
        if "not measured" in f.get("message")
    }
    assert failures == {f"{m} = {why}, expected {m} <= {b}" for (m, why), b in
                        zip(expected.items(), ("0.05", "0.003"), strict=True)}  # fmt: skip


def _run(n: int = 500, pose: bool = True, path: bool = False) -> RunData:
    t = np.arange(n) * 0.002
    X = np.zeros((n, 3)) if path else np.full((n, 3), np.nan)
    events = [] if pose else [{"kind": "backend", "level": "warning", "t": 0.0,
                               "text": f"{NO_POSE_SOURCE}: velocities read as 0"}]  # fmt: skip
    segs = [] if path else [Segment("hold", 0.0, 1.0, (0.0, 0.0, 0.0), 0.0)]
    return RunData(
        t=t, u=np.zeros((n, 3)), v_body=np.zeros((n, 3)), X=X, X_ref=np.zeros((n, 3)) + 0.01,
        xy=np.zeros((n, 2)), segments=segs, events=events, duration=1.0,
    )  # fmt: skip


def test_without_a_pose_source_what_needs_the_trunk_position_is_not_measured():
    m = compute(_run(pose=False))
    for name in ("velocity.drift", "velocity.hold.vx.achieved", "velocity.hold.vy.rmse"):
        assert why_unmeasured(m, name) == "not measured: no pose source", name
    assert "velocity.hold.omega.achieved" in flatten(m)  # the IMU's yaw rate is measured
    assert why_unmeasured(m, "velocity.hold.omega.achieved") == ""
    m = compute(_run(pose=False, path=True))
    assert why_unmeasured(m, "tracking.cross.max") == "not measured: no pose source"
    assert why_unmeasured(m, "tracking.yaw.max") == ""
    # measured, the same metrics have values
    m = compute(_run())
    assert why_unmeasured(m, "velocity.drift") == "" and flatten(m)["velocity.drift"] == 0.0
