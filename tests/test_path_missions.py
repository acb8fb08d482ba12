"""The shipped path missions, run headless, meet the tracking bounds the README reports."""

from pathlib import Path

import numpy as np
import pytest

from trotcli.analysis.tracking import tracking_stats
from trotcli.backends.pybullet_sim import PyBulletBackend
from trotcli.mission import load_mission
from trotcli.runner import DONE, run

MISSIONS = Path(__file__).resolve().parents[1] / "missions"

# max |error| over the whole mission: x (m), y (m), yaw (rad), cross-track (m)
BOUNDS = {
    "lemniscate": (0.025, 0.025, 0.025, None),  # half the paper's band (varying yaw)
    "lemniscate-constant-yaw": (0.0125, 0.0125, None, None),  # half the paper's band
    "lemniscate-fast": (0.05, 0.05, 0.05, None),  # the paper's band, t_f = 60 s
    "lemniscate-fast-constant-yaw": (0.05, 0.05, 0.05, None),
    "square": (None, None, None, 0.05),
    "circle": (0.025, 0.025, 0.025, None),
    "line": (0.025, 0.025, 0.025, None),
}


def test_every_path_mission_has_bounds():
    shipped = {p.stem for p in MISSIONS.glob("*.yaml") if "kind: velocity" not in p.read_text()}
    assert shipped == set(BOUNDS)


@pytest.mark.parametrize("name", sorted(BOUNDS))
def test_path_mission_is_tracked_within_bounds(name):
    m = load_mission(MISSIONS / f"{name}.yaml")
    be = PyBulletBackend(m.robot)
    try:
        res = run(m, be)
    finally:
        be.close()
    assert res.status == DONE, res.reason
    tr = res.trace
    assert tr.t[-1] == pytest.approx(m.duration, abs=0.01)
    stats = tracking_stats(tr.t, tr.X, tr.X_ref)
    for key, bound in zip(("x", "y", "yaw", "cross"), BOUNDS[name], strict=True):
        if bound is not None:
            assert stats[key].max <= bound, f"{name}: max |e_{key}| = {stats[key].max:.4f}"
    assert np.isfinite(tr.X).all()
