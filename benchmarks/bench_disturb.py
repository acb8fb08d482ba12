"""Benchmark: what the engine-agnostic disturbances cost per control tick.

    python benchmarks/bench_disturb.py [--ticks 5000] [--repeats 7]

Each wrapper of trotcli.disturb (motor factors, command latency, sensor noise, state latency,
pushes) and all of them stacked, in front of an inner backend that returns one fixed state (so
only the wrappers are timed), against the bare PyBullet step of the A1 standing. Medians of
``--repeats`` runs of ``--ticks`` ticks; the ratio is the share a wrapper adds to a tick.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CASES = {
    "motor": {"motor": {"strength": 0.9, "kp": 1.1}},
    "command latency 10 ms": {"latency": {"command_ms": 10}},
    "state latency 10 ms": {"latency": {"state_ms": 10}},
    "noise (all channels, bias walk)": {
        "noise": {"q": 0.001, "dq": 0.01, "gyro": 0.01, "orientation": 0.01, "velocity": 0.01,
                  "gyro_bias": [0, 0, 0.001], "gyro_walk": 0.001}},
    "push every 1 s": {"push": {"speed": 0.3, "every": 1.0}},
}  # fmt: skip


class Fixed:
    """An inner backend that costs nothing: the same state every tick."""

    state_age = 0.0

    def __init__(self, state) -> None:
        self.s = state

    def reset(self, start=None):
        return self.s

    def step(self, cmd):
        return self.s

    def kick(self, dv) -> None:
        pass

    impulse = kick


def robot_with(sim: dict):
    from trotcli.robot import load_robot, with_overrides
    from trotcli.yamlfile import Section

    return with_overrides(load_robot(ROOT / "robots" / "a1.yaml"), None, Section(sim, "bench"))


def per_tick(be, cmd, ticks: int) -> float:
    be.reset()
    t0 = time.perf_counter()
    for _ in range(ticks):
        be.step(cmd)
    return (time.perf_counter() - t0) / ticks


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args()
    from trotcli.backends import make_sim
    from trotcli.control.types import JointCommand
    from trotcli.disturb import wrap

    robot = robot_with({})
    eng = make_sim("pybullet", robot)
    state = eng.reset()
    cmd = JointCommand([0.0, 0.8, -1.6] * 4, [0.0] * 12, [50.0] * 12, [2.0] * 12, [0.0] * 12)
    bare = statistics.median(per_tick(eng, cmd, a.ticks) for _ in range(a.repeats))
    eng.close()
    print(f"bare PyBullet step: {bare * 1e6:.1f} µs/tick")
    cases = dict(CASES)
    every = {}
    for sim in CASES.values():
        every.update(sim)
    every["latency"] = {"command_ms": 10, "state_ms": 10}
    cases["all of them"] = every
    for name, sim in cases.items():
        be = wrap(Fixed(state), robot_with(sim), 0)
        cost = statistics.median(per_tick(be, cmd, a.ticks) for _ in range(a.repeats))
        print(f"{name:34s} {cost * 1e6:6.1f} µs/tick  {cost / bare:6.1%} of a bare step")


if __name__ == "__main__":
    main()
