"""Benchmark: logging cost and size, and `trot analyze` time.

    python benchmarks/bench_logs.py [--repeats R] [--no-long]

Prints the headless loop's real-time factor for the paper's lemniscate (90 s) with and without
logging (medians, the logged/unlogged ratio of each interleaved pair, and the fastest run),
the log's size per minute of robot time, and the time `trot analyze` needs (read + metrics,
in-process, median of 5) for that log and for a 10-minute one. A pure-Python reference loop,
timed before and after, says how fast the (shared) machine was meanwhile.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from trotcli.analysis.fromlog import run_data
from trotcli.analysis.metrics import compute
from trotcli.backends.pybullet_sim import PyBulletBackend
from trotcli.log import read_log
from trotcli.log.runlog import log_path, open_run_log
from trotcli.mission import load_mission
from trotcli.runner import mission_t_zero, run

ROOT = Path(__file__).resolve().parents[1]


def one_run(mission, out: Path | None) -> tuple[float, Path | None]:
    be = PyBulletBackend(mission.robot)
    log = None
    path = None
    if out is not None:
        path = log_path(out, mission.name)
        log = open_run_log(path, mission, t_zero=mission_t_zero(mission), backend="sim", seed=0)
    try:
        res = run(mission, be, log=log)
    finally:
        be.close()
        if log is not None:
            log.close("done")
    return res.t_robot / res.wall, path


def analyze_time(path: Path, n: int = 5) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        compute(run_data(read_log(path)))
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def cpu_reference() -> float:
    """ms for a fixed pure-Python loop: how fast this machine is at the moment. Shared VMs
    drift (this one between about 125 and 190 ms within minutes); read the real-time factors
    beside it."""

    def loop() -> float:
        s = 0.0
        for i in range(3_000_000):
            s += i * 0.5
        return s

    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        loop()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-long", action="store_true", help="skip the 10-minute log")
    a = ap.parse_args()
    m = load_mission(ROOT / "missions" / "lemniscate.yaml")
    ref_before = cpu_reference()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        with_log, without, path = [], [], None
        for _ in range(a.repeats):  # interleaved, so load changes hit both alike
            rtf, path = one_run(m, out)
            with_log.append(rtf)
            without.append(one_run(m, None)[0])
        ref_after = cpu_reference()
        print(
            f"machine speed: pure-Python reference loop {ref_before:.0f} ms before, "
            f"{ref_after:.0f} ms after (lower is faster)"
        )
        robot_s = m.duration + mission_t_zero(m)
        mb_min = path.stat().st_size / 1e6 / (robot_s / 60.0)
        ratios = [w / n for w, n in zip(with_log, without, strict=True)]
        print(
            f"lemniscate 90 s, headless, physics 1 kHz, control 500 Hz: real-time factor "
            f"median {statistics.median(with_log):.1f}x with logging, "
            f"{statistics.median(without):.1f}x without (target >= 12x); logged/unlogged "
            f"per pair: median {statistics.median(ratios):.2f}"
        )
        # A neighbour on the VM only ever slows a run down, so the fastest of the repeats is
        # the best estimate of what the code itself costs (timeit's reasoning); the medians
        # are what a user gets on the machine as it was.
        print(
            f"fastest of {a.repeats}: {max(with_log):.1f}x with logging, "
            f"{max(without):.1f}x without"
        )
        print(
            f"log size: {path.stat().st_size / 1e6:.1f} MB for {robot_s:.0f} s of robot time = "
            f"{mb_min:.1f} MB/min (target <= 10)"
        )
        print(
            f"trot analyze, {robot_s:.0f} s log: median {analyze_time(path):.2f} s (target <= 1 s)"
        )
        if not a.no_long:
            long = load_mission(ROOT / "missions" / "lemniscate.yaml")
            long.reference.path.laps = 600.0 / long.reference.path.t_f
            long.reference.duration = long.reference.path.duration + long.reference.ramp
            _, lp = one_run(long, out)
            print(
                f"trot analyze, 10-minute log ({lp.stat().st_size / 1e6:.0f} MB): median "
                f"{analyze_time(lp, 3):.2f} s (target <= 5 s)"
            )


if __name__ == "__main__":
    main()
