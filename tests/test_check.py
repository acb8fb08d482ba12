"""`trot check`: expectations as CI pass/fail, JUnit, parallel jobs, bad expectations."""

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SHORT = """kind: curve
curve: {type: line, start: [0, 0], end: [0.6, 0], speed: 0.3}
soft_start: 1.5
tracker: {lead_in: 0.5}
expect:
  fell: 0
  tracking.x.max: BOUND
  tracking.yaw.rms: {max: 0.05}
"""


def _trot(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "trotcli", *args], capture_output=True, text=True, cwd=cwd
    )


def _mission(tmp_path, name, bound):
    p = tmp_path / f"{name}.yaml"
    p.write_text(SHORT.replace("BOUND", str(bound)))
    return p


def test_check_passes_fails_and_writes_junit(tmp_path):
    good = _mission(tmp_path, "good", 0.05)
    bad = _mission(tmp_path, "strict", 1e-6)  # no trot is that precise
    junit = tmp_path / "out" / "junit.xml"
    r = _trot(
        "check",
        str(good),
        str(bad),
        "--jobs",
        "2",
        "--junit",
        str(junit),
        "--out",
        str(tmp_path / "logs"),
    )
    assert r.returncode == 1, r.stdout + r.stderr
    assert "1/2 missions passed" in r.stdout
    lines = [ln.split() for ln in r.stdout.splitlines()]
    assert lines[3][:2] == ["good", "tracking.x.max"] or any(
        ln[:2] == ["good", "tracking.x.max"] and ln[-1] == "PASS" for ln in lines
    )
    assert any(ln[:2] == ["strict", "tracking.x.max"] and ln[-1] == "FAIL" for ln in lines)
    suite = ET.parse(junit).getroot().find("testsuite")
    cases = suite.findall("testcase")
    assert len(cases) == 2 * 4  # per mission: completes + 3 thresholds
    failed = [c for c in cases if c.find("failure") is not None]
    assert len(failed) == 1 and failed[0].get("classname") == "trot.strict"
    assert "tracking.x.max" in failed[0].get("name")
    assert len(list((tmp_path / "logs").glob("*.mcap"))) == 2  # logs kept as artefacts

    r = _trot("check", str(good), "--out", str(tmp_path / "logs2"))
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.parametrize(
    "metric,needle",
    [
        ("tracking.x.maxx", "tracking metrics are"),
        ("velocity.drift", "only velocity scripts"),
        ("speed", "unknown metric"),
    ],
)
def test_bad_expectation_is_bad_input_before_anything_runs(tmp_path, metric, needle):
    p = tmp_path / "m.yaml"
    p.write_text(SHORT.replace("tracking.x.max: BOUND", f"{metric}: 1"))
    r = _trot("check", str(p), "--out", str(tmp_path / "logs"))
    assert r.returncode == 2
    assert r.stderr.strip().startswith(f"trot: error: {p}:7: expect.{metric}: ")
    assert needle in r.stderr
    assert not (tmp_path / "logs").exists()
