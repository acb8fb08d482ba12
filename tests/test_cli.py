"""The `trot` command as a user meets it: help, version, and bad input (exit 2, one line)."""

import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from trotcli import __version__
from trotcli.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_version_and_help():
    r = CliRunner().invoke(main, ["--version"])
    assert r.exit_code == 0 and __version__ in r.output
    r = CliRunner().invoke(main, ["--help"])
    assert r.exit_code == 0
    for name, cmd in main.commands.items():
        r = CliRunner().invoke(main, [name, "--help"])
        assert r.exit_code == 0, name
        assert "Usage:" in r.output and cmd.help.split()[0] in r.output


GOOD = """name: t
kind: velocity
robot: a1
segments:
  - {name: settle, duration: 1}
  - name: go
    duration: 2
    vx: 0.5
"""


@pytest.mark.parametrize(
    "old,new,line,field,needle",
    [
        ("    vx: 0.5", "    vx: 1.5", 8, "segments[1].vx", "exceeds the a1 limit |vx| <= 1"),
        ("    vx: 0.5", "    vx: fast", 8, "segments[1].vx", "must be a number"),
        ("    vx: 0.5", "    vz: 0.5", 8, "segments[1].vz", "unknown field"),
        ("    duration: 2", "    duration: -2", 7, "segments[1].duration", "must be > 0"),
        ("kind: velocity", "kind: dance", 2, "kind", "must be one of"),
        ("robot: a1", "robot: b2", 3, "robot", "no robot file"),
        (
            "  - {name: settle, duration: 1}",
            "  - {name: settle, duration: 1",
            5,
            "",
            "invalid YAML",
        ),
    ],
)
def test_bad_mission_exits_2_naming_file_line_and_field(tmp_path, old, new, line, field, needle):
    text = GOOD.replace(old, new)
    assert text != GOOD
    p = tmp_path / "m.yaml"
    p.write_text(text)
    r = subprocess.run(
        [sys.executable, "-m", "trotcli", "run", str(p)], capture_output=True, text=True, cwd=ROOT
    )
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1, r.stderr
    assert err[0].startswith(f"trot: error: {p}:")
    got_line = int(err[0].split(f"{p}:")[1].split(":")[0])
    assert abs(got_line - line) <= 1  # YAML flow errors are reported at the next token
    assert field in err[0] and needle in err[0]


def test_missing_mission_file_is_bad_input(tmp_path):
    r = CliRunner().invoke(main, ["run", str(tmp_path / "nope.yaml")])
    assert r.exit_code == 2


def test_run_prints_a_summary_and_exits_0(tmp_path):
    p = tmp_path / "short.yaml"
    p.write_text("kind: velocity\nsegments:\n  - {name: go, duration: 1.5, vx: 0.3, ramp: 0.5}\n")
    r = subprocess.run(
        [sys.executable, "-m", "trotcli", "run", str(p), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 0, r.stderr
    assert "go" in r.stdout and "vx got" in r.stdout
