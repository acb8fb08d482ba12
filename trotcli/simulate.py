"""Run a mission headless on the simulated A1: the backend opened, run, and always closed."""

from __future__ import annotations

from trotcli.runner import RunResult, run


def simulate(mission, *, seed: int = 0, engine: str = "pybullet", **run_kw) -> RunResult:
    """`trotcli.runner.run` on a fresh headless simulator of ``engine``
    (trotcli.backends.SIM_ENGINES), behind the mission's disturbances (keywords go to run)."""
    from trotcli.backends import make_sim

    be = make_sim(engine, mission.robot, seed=seed)
    try:
        return run(mission, be, **run_kw)
    finally:
        be.close()
