"""`trot replay --commands` of a run behind sensor noise logs the engine's truth, as the run did."""

from __future__ import annotations

import numpy as np
from click.testing import CliRunner

from trotcli.cli import main
from trotcli.log import read_log

MISSION = """\
kind: velocity
sim: {noise: {q: 0.01, dq: 0.5, gyro: 0.05}, latency: {command_ms: 4}}
segments:
  - {name: go, duration: 0.6, vx: 0.2, ramp: true}
"""


def test_commands_replay_of_a_noisy_run_reproduces_its_true_ticks(tmp_path):
    m = tmp_path / "noisy.yaml"
    m.write_text(MISSION)
    r = CliRunner().invoke(main, ["run", str(m), "--out", str(tmp_path / "a"), "-q"])
    assert r.exit_code == 0, r.output
    (src,) = (tmp_path / "a").glob("*.mcap")
    r = CliRunner().invoke(main, ["replay", str(src), "--commands", "--out", str(tmp_path / "b")])
    assert r.exit_code == 0, r.output
    (dst,) = (tmp_path / "b").glob("*.mcap")
    a, b = read_log(src).ticks, read_log(dst).ticks
    assert len(a) == len(b) > 1000
    # open loop, same commands (as logged, to 16 significant bits), same engine and seed:
    # nearly the same physics, so nearly the same truth; the noisy state the controller saw
    # would differ by the noise itself (σ 0.01 rad on q)
    dq = np.abs(a.q - b.q)
    assert np.sqrt((dq**2).mean()) < 1e-3
    assert np.abs(a.pos - b.pos).max() < 5e-3
