"""A velocity script's U is rate-limited to the robot's accel/alpha (issue 10, item 11).

Before the limit, a step from rest to vx 1.0 m/s validated and then tripped the power
protection 0.4 s into the step (1130 W > 1000 W).
"""

from __future__ import annotations

import subprocess
import sys
from math import hypot
from pathlib import Path

import numpy as np
import pytest

from trotcli.analysis.velocity import segment_results
from trotcli.mission import load_mission
from trotcli.mission.load import mission_from_text
from trotcli.robot import find_robot, load_robot, with_overrides
from trotcli.runner import DONE
from trotcli.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
VELOCITY = sorted(
    p for p in (ROOT / "missions").glob("*.yaml") if "kind: velocity" in p.read_text()
)
STEP = """kind: velocity
segments:
  - {name: settle, duration: 0.5}
  - {name: go, duration: 2.5, vx: 1.0}
"""


def a1():
    return with_overrides(load_robot(find_robot("a1")), None, None)


def rates(script, dt=0.002):
    t = np.arange(0.0, script.duration, dt)
    u = np.array([script.command(x) for x in t])
    du = np.diff(u, axis=0) / dt
    return t, u, np.hypot(du[:, 0], du[:, 1]).max(), np.abs(du[:, 2]).max()


def test_a_step_becomes_a_ramp_at_the_acceleration_limit():
    m = mission_from_text(STEP, "step.yaml", a1())
    lim = m.robot.limits
    t, u, lin, ang = rates(m.script)
    assert lin <= lim.accel * (1 + 1e-6) and ang == 0.0
    go = m.script.segments[1]
    assert go.ramp == pytest.approx(1.0 / lim.accel)  # 2 s at 0.5 m/s^2
    assert m.script.command(go.start + go.ramp) == (1.0, 0.0, 0.0)
    assert m.script.command(go.start + 0.5 * go.ramp)[0] == pytest.approx(0.5)
    assert len(m.warnings) == 2  # the step, and that the script ends moving
    assert m.warnings[0].startswith("step.yaml:4: segments[1] 'go': a step (vx 0 -> 1 m/s)")
    assert "command_limits.accel 0.5 m/s^2" in m.warnings[0] and "2.00 s" in m.warnings[0]


def test_turning_and_moving_ramp_together_within_both_limits():
    text = (
        "kind: velocity\nsegments:\n  - {name: arc, duration: 3, vx: 0.3, vy: 0.2, omega: 1.0}\n"
        "  - {name: back, duration: 3, vx: -0.3, omega: -1.0, ramp: 0.5}\n  - {duration: 3}\n"
    )
    m = mission_from_text(text, "m.yaml", a1())
    lim = m.robot.limits
    _, _, lin, ang = rates(m.script)
    assert lin <= lim.accel * (1 + 1e-6) and ang <= lim.alpha * (1 + 1e-6)
    arc, back, _ = m.script.segments
    assert arc.ramp == pytest.approx(hypot(0.3, 0.2) / lim.accel)
    assert back.ramp == pytest.approx(hypot(0.6, 0.2) / lim.accel)
    # all axes arrive together: the command keeps its direction along the ramp
    mid = m.script.command(arc.start + 0.5 * arc.ramp)
    assert mid == pytest.approx((0.15, 0.1, 0.5))
    assert (
        "a 0.5 s ramp (vx 0.3 -> -0.3 m/s, vy 0.2 -> 0 m/s, omega 1 -> -1 rad/s)" in (m.warnings[1])
    )


def test_a_ramp_longer_than_its_segment_carries_on_from_where_u_got():
    text = (
        "kind: velocity\nsegments:\n  - {name: a, duration: 1, vx: 1.0}\n  - {name: b, duration: 4}"
    )
    m = mission_from_text(text, "m.yaml", a1())
    a, b = m.script.segments
    assert a.held[1] - a.held[0] < 0  # no steady state: the analysis reports none
    assert "U gets to vx 0.50 m/s and the segment has no steady state" in m.warnings[0]
    assert b.u0 == pytest.approx((0.5, 0.0, 0.0)) and b.ramp == pytest.approx(1.0)
    assert m.script.command(1.5)[0] == pytest.approx(0.25)
    assert len(m.warnings) == 2


def test_an_angular_step_is_ramped_at_alpha():
    text = (
        "kind: velocity\nsegments:\n  - {name: spin, duration: 2, omega: 1.0}\n  - {duration: 1}\n"
    )
    m = mission_from_text(text, "m.yaml", a1())
    assert m.script.segments[0].ramp == pytest.approx(1.0 / m.robot.limits.alpha)
    assert "command_limits.alpha 2 rad/s^2" in m.warnings[0]


@pytest.mark.parametrize("path", VELOCITY, ids=lambda p: p.stem)
def test_shipped_scripts_are_within_the_limits_as_written(path):
    m = load_mission(path)
    assert m.warnings == []


def test_validate_says_so_naming_the_segment(tmp_path):
    p = tmp_path / "step.yaml"
    p.write_text(STEP + "  - {name: stop, duration: 3, ramp: 2}\n")
    r = subprocess.run(
        [sys.executable, "-m", "trotcli", "validate", str(p)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 0 and r.stdout.startswith(f"ok  {p}")
    assert r.stderr.splitlines() == [
        f"trot: warning: {p}:4: segments[1] 'go': a step (vx 0 -> 1 m/s) is faster than the "
        "robot can follow (command_limits.accel 0.5 m/s^2): U ramps over 2.00 s instead"
    ]


def test_a_step_to_full_speed_runs_without_a_trip_or_a_fall():
    from trotcli.backends import engine_robot

    m = mission_from_text(STEP, "step.yaml", engine_robot(a1(), "pybullet"))  # PyBullet's gains
    res = simulate(m)
    assert res.status == DONE, res.reason
    tr = res.trace
    # the controller takes the script's U once per step (t_s): no jump bigger than a step's worth
    du = np.diff(tr.u, axis=0)
    assert (
        np.hypot(du[:, 0], du[:, 1]).max() <= m.robot.limits.accel * m.robot.controller.t_s * 1.01
    )
    go = segment_results(m.script.segments, tr.t, tr.v_body, tr.pose[:, :2])[1]
    assert abs(go.achieved[0] - 1.0) <= 0.1, go
