"""Benchmark: missions closed on the estimated state (`sim: {estimated_state: kf}`), measured
against the truth, as `trot analyze` reports them from the logs.

    python benchmarks/bench_estimated_state.py [--engine pybullet] [--estimator kf]
        [--missions lemniscate,forward-0.5,turn-1.0] [--out DIR]

Each mission runs three times on the engine: fed the truth, fed the estimate with the
simulator's exact sensors, and fed the estimate with A1-like sensor noise (the noise of
benchmarks/bench_estimator.py's closed loop: q 0.001 rad, q̇ 0.1 rad/s, gyro 0.01 rad/s,
accelerometer 0.2 m/s², per tick). Prints per run: the tracking error's max |x|, |y|, |yaw|
against the truth (paths) or the worst steady |velocity error| (scripts), and the estimate's
own error: position max, velocity RMS, yaw max, drift at the end as % of the distance.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
A1_NOISE = {"noise.q": 0.001, "noise.dq": 0.1, "noise.gyro": 0.01, "noise.acc": 0.2}


def run_one(path: Path, engine: str, overrides: dict, out: Path) -> Path:
    from trotcli.backends import BACKEND_OF, make_sim, model_info
    from trotcli.log.runlog import log_path, open_run_log
    from trotcli.mission.load import load_mission
    from trotcli.runner import mission_t_zero, run

    m = load_mission(path, engine=engine, sim_overrides=overrides or None)
    lp = log_path(out, m.name)
    be = make_sim(engine, m.robot, seed=0)
    log = open_run_log(
        lp, m, t_zero=mission_t_zero(m), backend=BACKEND_OF[engine], seed=0, model=model_info(be)
    )
    res = None
    try:
        res = run(m, be, log=log)
    finally:
        log.close(res.reason or res.status if res is not None else "crashed")
        be.close()
    return lp


def row(label: str, log: Path) -> list[str]:
    from trotcli.analysis.fromlog import read_run
    from trotcli.analysis.metrics import compute

    _, rd = read_run(log)
    m = compute(rd)

    def g(x, nd=3):
        return "—" if x is None else f"{x:.{nd}f}"

    tr = m.get("tracking")
    if tr:
        follow = f"x {g(tr['x']['max'])}  y {g(tr['y']['max'])}  yaw {g(tr['yaw']['max'])}"
    else:
        errs = [
            abs(s[a]["error"])
            for s in m["velocity"]["segments"]
            for a in ("vx", "vy", "omega")
            if s[a]["error"] is not None
        ]
        follow = f"worst |dv| {g(max(errs) if errs else None)}"
    e = m.get("estimate")
    est = (
        f"pos max {g(e['position']['max'])} m  vel rms {g(e['velocity']['rms'], 4)} m/s  "
        f"yaw max {g(e['yaw']['max'], 4)}  drift {g(e['drift'])} m = "
        f"{g(e['drift_percent'], 2)} % of {g(e['distance'], 1)} m"
        if e
        else "(the truth)"
    )
    return [label, m["status"], follow, est]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", default="pybullet")
    ap.add_argument("--estimator", default="kf")
    ap.add_argument("--missions", default="lemniscate,forward-0.5,turn-1.0")
    ap.add_argument("--out", type=Path, default=None, help="keep the logs here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        rows = []
        for name in args.missions.split(","):
            path = ROOT / "missions" / f"{name}.yaml"
            for label, ov in (
                ("truth", {}),
                (f"{args.estimator}, exact", {"estimated_state": args.estimator}),
                (f"{args.estimator}, A1-like", {"estimated_state": args.estimator, **A1_NOISE}),
            ):
                rows.append([name, *row(label, run_one(path, args.engine, ov, out))])
                print("  ".join(rows[-1]), flush=True)


if __name__ == "__main__":
    main()
