"""What every `trot run` leaves behind: a log Rerun reads, that survives kills, replays exactly,
and that `trot analyze` measures correctly."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from test_log_rerun import column, convert, entities

from trotcli.control.types import JointCommand, RobotState
from trotcli.log import LogWriter, read_log
from trotcli.mission import load_mission
from trotcli.robot import resolve_urdf

ROOT = Path(__file__).resolve().parents[1]
LINE = """kind: curve
curve: {type: line, start: [0, 0], end: [0.9, 0.3], speed: 0.3}
yaw: tangent
soft_start: 1.5
tracker: {lead_in: 0.5}
"""


def trot(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "trotcli", *args], capture_output=True, text=True, cwd=ROOT, **kw
    )


def only_log(folder: Path) -> Path:
    logs = sorted(folder.glob("*.mcap"))
    assert len(logs) == 1, logs
    return logs[0]


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    m = d / "line.yaml"
    m.write_text(LINE)
    r = trot("run", "-q", str(m), "--out", str(d / "logs"))
    assert r.returncode == 0, r.stderr
    path = only_log(d / "logs")
    assert f"log: {path}" in r.stdout and f"log: {path}" in r.stderr  # named at start and end
    return m, path


def test_run_log_opens_in_rerun_with_robot_path_state_steps_and_events(run_log, tmp_path):
    _, log = run_log
    convert(log, tmp_path / "run.rrd")
    ents = entities(tmp_path / "run.rrd")
    urdf = ET.parse(resolve_urdf("a1/a1.urdf")).getroot()
    links = {link.get("name") for link in urdf.findall("link")}
    frames = set()
    for batches in ents.values():
        for name in ("Transform3D:child_frame", "CoordinateFrame:frame"):
            for row in column(batches, name):
                frames.update(row if isinstance(row, list) else [row])
    assert links - {"trunk"} <= frames  # a transform for every URDF link
    assert any("robot_description" in e for e in ents)  # the robot model
    path = column(ents["/reference_path"], "Points3D:positions")
    assert path and np.array(path[0])[-1, :2] == pytest.approx([0.9, 0.3], abs=1e-3)
    ticks = column(ents["/tick"], "trot.Tick:message")
    steps = column(ents["/step"], "trot.Step:message")
    d = read_log(log)
    assert len(ticks) == len(d.ticks) > 4000
    assert len(steps) == len(d.steps) > 20
    texts = [t for batches in ents.values() for t in column(batches, "TextLog:text")]
    assert any("controller: trot" in str(t) for t in texts)
    assert any("done" in str(t) for t in texts)


def test_run_log_carries_mission_config_and_metadata(run_log):
    mission, log = run_log
    d = read_log(log)
    assert d.mission_text == mission.read_text()
    assert d.metadata["backend"] == "sim" and d.metadata["seed"] == "0"
    assert d.metadata["trotcli_version"] and d.metadata["start_time"]
    assert d.config["robot"]["controller"]["t_s"] == 0.2
    assert d.config["mission"]["kind"] == "curve"
    kinds = [e.kind for e in d.events]
    assert kinds[0] == "start" and "end" in kinds and kinds[-1] == "close"
    assert not d.truncated


def test_same_mission_and_seed_give_identical_logs_and_replay_says_so(run_log, tmp_path):
    mission, log = run_log
    r = trot("run", "-q", str(mission), "--out", str(tmp_path / "again"))
    assert r.returncode == 0
    a, b = read_log(log).ticks, read_log(only_log(tmp_path / "again")).ticks
    for name in ("q", "dq", "tau", "q_ref", "tau_ff", "pos", "quat", "vel"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    r = trot("replay", str(log), "--out", str(tmp_path / "replay"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "reproduced exactly" in r.stdout
    r = trot("run", "-q", str(mission), "--seed", "3", "--out", str(tmp_path / "seed3"))
    c = read_log(only_log(tmp_path / "seed3")).ticks
    assert not np.array_equal(a.q[:100], c.q[:100])  # the seed does change the run


def test_replay_of_commands_writes_a_comparable_log(run_log, tmp_path):
    _, log = run_log
    r = trot("replay", "--commands", str(log), "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    new = only_log(tmp_path)
    a, b = read_log(log), read_log(new)
    assert len(b.ticks) == len(a.ticks)
    np.testing.assert_array_equal(a.ticks.q_ref, b.ticks.q_ref)  # the commands, replayed
    assert b.metadata["replay_of"] == str(log)
    # open loop from the same start: the simulator goes about the same way
    assert np.abs(a.ticks.pos[-1] - b.ticks.pos[-1])[:2].max() < 0.1


def _realtime_run(tmp_path, seconds_before_signal: float, sig) -> tuple[Path, int, str]:
    m = tmp_path / "long.yaml"
    m.write_text("kind: velocity\nsegments:\n  - {name: go, duration: 30, vx: 0.3, ramp: 1}\n")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "trotcli",
            "run",
            "-q",
            "--realtime",
            str(m),
            "--out",
            str(tmp_path / "logs"),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(seconds_before_signal)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    return only_log(tmp_path / "logs"), proc.returncode, out + err


def test_sigint_ends_the_mission_cleanly_with_a_complete_log(tmp_path):
    log, code, out = _realtime_run(tmp_path, 6.0, signal.SIGINT)
    assert code == 1
    assert "mission failed: stopped" in out and "Traceback" not in out
    d = read_log(log)
    assert not d.truncated
    abort = [e for e in d.events if e.kind == "abort"]
    assert len(abort) == 1 and "SIGINT" in abort[0].text
    assert d.events[-1].kind == "close"
    assert d.ticks.t[-1] >= abort[0].t + 0.9  # damped for about a second before stopping


def test_sigkill_loses_at_most_about_a_second_and_recover_repairs(tmp_path):
    log, code, _ = _realtime_run(tmp_path, 6.0, signal.SIGKILL)
    assert code == -signal.SIGKILL
    d = read_log(log)
    assert d.truncated
    assert d.ticks.t[-1] >= 6.0 - 1.0 - 1.0  # 6 s of wall time ran; flushed every second
    r = trot("analyze", str(log))
    assert r.returncode == 0 and "truncated" in r.stdout
    r = trot("recover", str(log), "-o", str(tmp_path / "fixed.mcap"))
    assert r.returncode == 0, r.stderr
    fixed = read_log(tmp_path / "fixed.mcap")
    assert not fixed.truncated and len(fixed.ticks) == len(d.ticks)
    convert(tmp_path / "fixed.mcap", tmp_path / "fixed.rrd")  # without --recover
    ents = entities(tmp_path / "fixed.rrd")
    assert len(column(ents["/tick"], "trot.Tick:message")) == len(d.ticks)


def _state(t, x, y, yaw):
    return RobotState(
        t=t,
        q=[0.0] * 12,
        dq=[0.0] * 12,
        tau=[0.0] * 12,
        quat=(math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)),
        gyro=(0.0, 0.0, 0.0),
        pos=(x, y, 0.3),
        vel=(0.0, 0.0, 0.0),
    )


def test_analyze_returns_the_known_errors_of_a_synthetic_log(tmp_path):
    """A log whose robot sits exactly e(t) away from its reference: analyze must say e."""
    mission = tmp_path / "m.yaml"
    mission.write_text(LINE)
    m = load_mission(mission)
    t_zero = 0.5
    offset = (-0.133, 0.0)  # tracked point from the trunk origin (C + c)
    config = {
        "robot": {"controller": {"rate": 500.0}},
        "mission": {
            "kind": "curve",
            "duration": 10.0,
            "t_zero": t_zero,
            "tracked_point": list(offset),
        },
    }
    log = tmp_path / "known.mcap"
    cmd = JointCommand.zero()
    n = 5000  # 10 s at 500 Hz
    with LogWriter(
        log,
        robot=m.robot,
        mission_path=str(mission),
        mission_text=LINE,
        config=config,
        metadata={"backend": "sim"},
    ) as w:
        for k in range(int(t_zero * 500) + n):
            t = k / 500.0
            tm = t - t_zero
            ref = (0.1 * tm, 0.05 * tm, 0.2)
            ex = 0.02 * math.sin(math.pi * tm / 10.0)  # max 0.02 at tm = 5 s
            ey = -0.01
            eyaw = 0.03 if 4.0 <= tm < 4.5 else 0.0
            X = (ref[0] - ex, ref[1] - ey, ref[2] - eyaw)
            c, s = math.cos(X[2]), math.sin(X[2])
            origin = (
                X[0] - (c * offset[0] - s * offset[1]),
                X[1] - (s * offset[0] + c * offset[1]),
            )
            w.tick(
                t,
                _state(t, origin[0], origin[1], X[2]),
                cmd,
                (0.0, 0.0, 0.0),
                ref if tm >= 0 else (math.nan,) * 3,
            )
        w.event(t, "info", "done", "end")
    out = tmp_path / "a.json"
    r = trot("analyze", str(log), "--json", str(out))
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert doc["schema"] == "trot.analysis/1"
    tr = doc["logs"][0]["metrics"]["tracking"]
    assert tr["x"]["max"] == pytest.approx(0.02, abs=2e-6)
    assert tr["x"]["t_max"] == pytest.approx(5.0, abs=0.002)
    assert tr["x"]["rms"] == pytest.approx(0.02 / math.sqrt(2), abs=2e-5)
    assert tr["x"]["mean"] == pytest.approx(0.02 * 2 / math.pi, abs=2e-5)
    assert tr["y"]["mean"] == pytest.approx(-0.01, abs=2e-6)
    assert tr["y"]["std"] == pytest.approx(0.0, abs=2e-6)
    assert tr["yaw"]["max"] == pytest.approx(0.03, abs=2e-6)
    assert tr["yaw"]["t_max"] == pytest.approx(4.0, abs=0.002)
    assert tr["yaw"]["rms"] == pytest.approx(0.03 * math.sqrt(0.5 / 10.0), abs=2e-5)
    # the path runs along (2, 1)/sqrt(5): cross-track = e projected on its right normal
    cross = (1 * 0.02 * 2 / math.pi - 2 * -0.01) / math.sqrt(5)
    assert tr["cross"]["mean"] == pytest.approx(cross, abs=2e-5)
    assert doc["logs"][0]["metrics"]["status"] == "done"


def test_analyze_writes_plot_json_and_evo_file_and_compares_logs(run_log, tmp_path):
    _, log = run_log
    r = trot(
        "analyze",
        str(log),
        str(log),
        "--plot",
        str(tmp_path / "p.png"),
        "--json",
        str(tmp_path / "a.json"),
        "--evo",
        str(tmp_path / "poses.mcap"),
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.count(log.name) >= 2  # one comparison row per log
    png = (tmp_path / "p.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    assert len(json.loads((tmp_path / "a.json").read_text())["logs"]) == 2
    assert (tmp_path / "poses.mcap").stat().st_size > 1000


def test_analyze_of_a_non_log_is_bad_input(tmp_path):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap file")
    r = trot("analyze", str(bad))
    assert r.returncode == 2 and r.stderr.startswith("trot: error: ") and str(bad) in r.stderr
    assert "Traceback" not in r.stderr
