"""Benchmark: `trot sweep` on 2 local processes against 1, and what the sweep machinery costs
a cell beyond the simulation itself.

    python benchmarks/bench_sweep.py [--cells N] [--repeats R] [--mission FILE] [--no-long]

Scale: the same N cells (the mission over N friction values, pybullet) through the sweep's
executor and store with --jobs 1 and --jobs 2, taking turns; the ratio of the medians (issue
12's target: >= 1.8x). It needs two idle cores: on a shared machine, read it with the load.

Overhead: a whole sweep on one process, minus the cells' own work as their workers time it
(load the mission with its values, make the simulator, run with a log, the metrics from the
log: what `trot check` does, and what a cell run directly in this process costs, printed
beside it). What is left is the machinery: the pool, pickling, the cell's JSON, the verdict,
the progress. Sweeps of 2 and N cells split it into a per-cell cost (the slope) and a fixed
one (the pool's start, once per sweep); the per-cell cost is shown as a share of a 90 s
mission's run (the lemniscate, run once directly; target <= 2 %).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from trotcli.check import SharedStop
from trotcli.sweep.cells import build
from trotcli.sweep.execute import run_cells
from trotcli.sweep.local import LocalExecutor
from trotcli.sweep.spec import load_sweep
from trotcli.sweep.store import Store

ROOT = Path(__file__).resolve().parents[1]


def make_sweep(folder: Path, mission: Path, n: int) -> tuple:
    frictions = ", ".join(f"{0.5 + 0.05 * i:.2f}" for i in range(n))
    p = folder / f"bench-{n}.yaml"
    p.write_text(f"missions: [{mission}]\naxes:\n  friction: [{frictions}]\n")
    sweep = load_sweep(p)
    return sweep, build(sweep)


def sweep_wall(sweep, cells, jobs: int) -> tuple[float, float]:
    """Wall time of the whole sweep (pool start to last cell saved), in a fresh folder, and
    the sum of the cells' own times in their workers (load, simulate, log, metrics)."""
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(Path(tmp))
        store.create()
        stop = SharedStop()
        t0 = time.perf_counter()
        ex = LocalExecutor(jobs, stop)
        try:
            res = run_cells(cells, store, ex, sweep.criteria, stop, {})
        finally:
            ex.close()
        wall = time.perf_counter() - t0
    bad = [r for r in res.values() if r["status"] not in ("done", "fell")]
    if bad or len(res) != len(cells):
        raise SystemExit(f"a cell did not run: {bad[:1]}")
    return wall, sum(r["wall"] for r in res.values())


def direct(mission: Path, values: dict, engine: str = "pybullet") -> tuple[float, float]:
    """(wall s, robot s) of one run with no sweep machinery: what `trot check` does."""
    from trotcli.analysis.fromlog import run_data
    from trotcli.analysis.metrics import compute, flatten
    from trotcli.backends import make_sim
    from trotcli.log import read_log
    from trotcli.log.runlog import log_path, open_run_log
    from trotcli.mission.load import load_mission
    from trotcli.runner import mission_t_zero, run

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        m = load_mission(mission, engine=engine, sim_overrides=values)
        lp = log_path(Path(tmp), m.name)
        log = open_run_log(lp, m, t_zero=mission_t_zero(m), backend=engine, seed=0)
        be = make_sim(engine, m.robot, seed=0)
        try:
            res = run(m, be, log=log)
        finally:
            be.close()
            log.close(res.status if "res" in locals() else "crashed")
        flatten(compute(run_data(read_log(lp))))
        return time.perf_counter() - t0, res.t_robot


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--mission", type=Path, default=ROOT / "sweeps/missions/smoke-forward.yaml")
    ap.add_argument("--no-long", action="store_true", help="skip the 90 s mission's direct run")
    a = ap.parse_args()
    mission = a.mission.resolve()
    with tempfile.TemporaryDirectory() as tmp:
        big, big_cells = make_sweep(Path(tmp), mission, a.cells)
        small, small_cells = make_sweep(Path(tmp), mission, 2)
        one, two, t_small, t_big, o_small, o_big, d = [], [], [], [], [], [], []
        for r in range(a.repeats):
            order = (1, 2) if r % 2 == 0 else (2, 1)  # taking turns: drifts in load cancel
            for jobs in order:
                wall, cells_wall = sweep_wall(big, big_cells, jobs)
                (one if jobs == 1 else two).append(wall)
                if jobs == 1:
                    t_big.append(wall)
                    o_big.append(wall - cells_wall)
            wall, cells_wall = sweep_wall(small, small_cells, 1)
            t_small.append(wall)
            o_small.append(wall - cells_wall)
            d.append(direct(mission, big_cells[r % len(big_cells)].values)[0])

    m1, m2 = statistics.median(one), statistics.median(two)
    print(f"scale: {a.cells} cells of {mission.name}, median of {a.repeats}")
    print(f"  --jobs 1  {m1:7.2f} s")
    print(f"  --jobs 2  {m2:7.2f} s")
    print(f"  ratio     {m1 / m2:7.2f}x   (target >= 1.8x; needs 2 idle cores)")
    slope = (statistics.median(t_big) - statistics.median(t_small)) / (a.cells - 2)
    cell = statistics.median(d)
    # the sweep's time outside the cells' own work, for 2 and N cells: slope = per cell
    over = (statistics.median(o_big) - statistics.median(o_small)) / (a.cells - 2)
    fixed = statistics.median(o_small) - 2 * over
    print("overhead (one process):")
    print(f"  a cell run directly          {cell * 1e3:8.1f} ms (median, in this process)")
    print(f"  a cell through the sweep     {slope * 1e3:8.1f} ms (slope of 2 and {a.cells} cells)")
    print(f"  per-cell overhead            {over * 1e3:8.1f} ms (sweep time outside the cells)")
    print(f"  fixed: the pool's start      {fixed * 1e3:8.1f} ms (once per sweep)")
    if not a.no_long:
        wall90, robot90 = direct(ROOT / "missions" / "lemniscate.yaml", {})
        print(f"  the lemniscate (t_f 90 s, {robot90:.1f} s robot) directly: {wall90:.2f} s")
        print(f"  per-cell overhead / its run  {100 * over / wall90:8.2f} %   (target <= 2 %)")
        one_cell = 100 * (over + fixed) / wall90
        print(f"  with the pool's start        {one_cell:8.2f} % (a 1-cell sweep)")


if __name__ == "__main__":
    main()
