"""Benchmark: controller tick cost and the real-time factor of the headless simulated loop.

    python benchmarks/bench_core.py [--ticks N] [--repeats R]

Prints medians (and p99 for the tick). Not a test: these machines are shared and noisy, so
read the numbers next to each other, not against a hard threshold.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from trotcli.backends.pybullet_sim import PyBulletBackend
from trotcli.control.controller import Controller
from trotcli.mission import load_mission
from trotcli.runner import run

ROOT = Path(__file__).resolve().parents[1]


def controller_tick_us(n: int) -> list[float]:
    """Time Controller.tick (all four legs) on states recorded from a real trotting run."""
    m = load_mission(ROOT / "missions" / "forward-0.5.yaml")
    be = PyBulletBackend(m.robot)
    ctrl = Controller(m.robot)
    state = be.reset()
    dt = m.robot.controller.dt
    recorded = []
    for k in range(int((ctrl.t_trot0 + 3.0) / dt)):
        t = k * dt
        cmd = ctrl.tick(t, state, (0.5, 0.0, 0.3))
        state = be.step(cmd)
        if t >= ctrl.t_trot0:
            recorded.append((t, state))
    be.close()
    out = []
    perf = time.perf_counter_ns
    for i in range(n):
        t, s = recorded[i % len(recorded)]
        t0 = perf()
        ctrl.tick(t, s, (0.5, 0.0, 0.3))
        out.append((perf() - t0) / 1000.0)
    return out


def loop_rtf(mission: str) -> float:
    m = load_mission(ROOT / "missions" / mission)
    be = PyBulletBackend(m.robot)
    try:
        res = run(m, be)
    finally:
        be.close()
    return res.t_robot / res.wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ticks", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--mission", default="forward-0.5.yaml")
    a = ap.parse_args()
    us = sorted(controller_tick_us(a.ticks))
    med, p99 = statistics.median(us), us[int(0.99 * len(us))]
    print(
        f"controller tick (4 legs): median {med:.1f} us, p99 {p99:.1f} us "
        f"(targets 50 / 150 us; {a.ticks} ticks)"
    )
    rtfs = [loop_rtf(a.mission) for _ in range(a.repeats)]
    print(
        f"headless loop ({a.mission}, physics 1 kHz, control 500 Hz): real-time factor "
        f"median {statistics.median(rtfs):.1f}x over {a.repeats} runs "
        f"({', '.join(f'{r:.1f}' for r in rtfs)}; target 12x)"
    )


if __name__ == "__main__":
    main()
