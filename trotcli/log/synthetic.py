"""A made-up run, to test the log with and to measure what logging costs.

    python -m trotcli.log.synthetic              # µs per tick() and MB/min, 60 s synthetic
    python -m trotcli.log.synthetic --sim        # also the real loop: PyBullet + controller

The synthetic trot has smooth joint motion plus sensor-like noise, so that compression is not
flattered. Timings on a shared 2-core machine vary by ±30 % from run to run.
"""

from __future__ import annotations

import argparse
import math
import random
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from trotcli.control.types import STANCE, SWING, JointCommand, RobotState
from trotcli.log.writer import LogWriter
from trotcli.robot import Robot, find_robot, load_robot

RATE = 500.0  # Hz, control ticks
STEP_EVERY = 50  # ticks per controller step (10 Hz)
NAN = float("nan")

Tick = tuple[float, RobotState, JointCommand]
Step = tuple[float, tuple, tuple, tuple, tuple, tuple]


def synthetic_ticks(seconds: float, seed: int = 0) -> Iterator[Tick]:
    """(t, state, command) at 500 Hz of a made-up trot at 0.3 m/s, turning at 0.1 rad/s."""
    rng = random.Random(seed)
    gauss = rng.gauss
    stand = (0.0, 0.8, -1.6)
    x = y = yaw = 0.0
    for i in range(round(seconds * RATE)):
        t = i / RATE
        phase_angle = 2 * math.pi * t / 0.4  # 0.2 s stance + 0.2 s swing
        q, dq, q_ref, tau_ff = [], [], [], []
        for leg in range(4):
            s = math.sin(phase_angle + (math.pi if leg in (1, 2) else 0.0))
            for j in range(3):
                ref = stand[j] + 0.15 * s * (1 if j else 0.3)
                q_ref.append(ref)
                q.append(ref + gauss(0, 2e-3))
                dq.append(0.15 * 2 * math.pi / 0.4 * math.cos(phase_angle) + gauss(0, 0.05))
                tau_ff.append((-8.0 if j == 2 else 3.0) * (1 + 0.3 * s))
        tau = [f + gauss(0, 0.2) for f in tau_ff]
        yaw += 0.1 / RATE
        x += 0.3 * math.cos(yaw) / RATE
        y += 0.3 * math.sin(yaw) / RATE
        stance_fr = math.sin(phase_angle) >= 0
        state = RobotState(
            t=t + abs(gauss(0, 2e-5)),  # a hardware-like clock: the state is a little late
            q=q,
            dq=dq,
            tau=tau,
            quat=(math.cos(yaw / 2), gauss(0, 1e-3), gauss(0, 1e-3), math.sin(yaw / 2)),
            gyro=(gauss(0, 0.02), gauss(0, 0.02), 0.1 + gauss(0, 0.02)),
            pos=(x, y, 0.3 + 0.005 * math.sin(2 * phase_angle)),
            vel=(0.3 * math.cos(yaw) + gauss(0, 0.01), 0.3 * math.sin(yaw), gauss(0, 0.01)),
            contact=(stance_fr, not stance_fr, not stance_fr, stance_fr),
            omega_world=(gauss(0, 0.02), gauss(0, 0.02), 0.1 + gauss(0, 0.02)),
        )
        a, b = (STANCE, SWING) if stance_fr else (SWING, STANCE)
        cmd = JointCommand(
            q=q_ref, dq=[0.0] * 12, kp=[50.0] * 12, kd=[5.0] * 12, tau=tau_ff, phase=[a, b, b, a]
        )
        yield t, state, cmd


def a1() -> Robot:
    return load_robot(find_robot("a1"))


@dataclass
class Written:
    """Everything a synthetic run handed to the writer, to compare a reader's output with."""

    path: Path
    start_ns: int
    mission_text: str
    config: dict
    ticks: list[Tick] = field(default_factory=list)
    steps: list[Step] = field(default_factory=list)
    events: list[tuple[float, str, str, str]] = field(default_factory=list)  # t, level, text, kind
    path_points: list[tuple[float, float, float]] = field(default_factory=list)


def write_synthetic(
    path: Path,
    seconds: float = 3.0,
    *,
    start_ns: int = 1_700_000_000_123_456_789,
    close: bool = True,
    **writer_options,
) -> Written:
    """Log a whole synthetic run: the path, ticks, 10 Hz steps (errors NaN for the first
    second, as in a velocity phase) and events of every level."""
    robot = a1()
    w = Written(
        path,
        start_ns,
        mission_text="name: square\nwaypoints: [[0, 0], [1, 0]]\n# comment kept verbatim\n",
        config={"controller": {"rate": 500.0, "kp": 50.0}, "limits": [1.0, 0.3, 1.0]},
    )
    log = LogWriter(
        path,
        robot=robot,
        mission_path="missions/square.yaml",
        mission_text=w.mission_text,
        config=w.config,
        metadata={"seed": 7, "backend": "synthetic", "note": None},
        start_ns=start_ns,
        **writer_options,
    )

    def event(t: float, level: str, text: str, kind: str) -> None:
        log.event(t, level, text, kind)
        w.events.append((t, level, text, kind))

    w.path_points = [(0.01 * i, 0.002 * i * i, 0.0) for i in range(50)]
    log.reference_path(w.path_points)
    event(0.0, "info", "mission started", "start")
    for i, (t, state, cmd) in enumerate(synthetic_ticks(seconds, seed=1)):
        log.tick(t, state, cmd)
        w.ticks.append((t, state, cmd))
        if i % STEP_EVERY == 0:
            step: Step = (
                t,
                (0.3, 0.0, 0.1),
                (0.29 + 1e-3 * t, -0.01, 0.09),
                (state.pos[0] + 0.01, state.pos[1], t / 10),
                (state.pos[0], state.pos[1], t / 10 + 0.01),
                (NAN if t < 1.0 else 0.01 * t, -0.002, NAN),
            )
            log.step(*step)
            w.steps.append(step)
        if i == 700:
            event(t, "warning", "foot slip on FR", "slip")
        if i == 1001:
            event(t, "error", "command saturated", "limit")
    event(min(2.5, seconds), "debug", "ünïcödé ok", "")
    if close:
        log.close("finished")
        log.close("again")  # idempotent: no second event
        w.events.append((w.ticks[-1][0], "info", "log closed: finished", "close"))
    return w


def bench_synthetic(seconds: float, directory: Path) -> tuple[float, float]:
    """(µs per tick() call, MB per minute of robot time) of a synthetic run."""
    ticks = list(synthetic_ticks(seconds))
    path = directory / "bench.mcap"
    log = LogWriter(
        path, robot=a1(), mission_path="m.yaml", mission_text="", config={}, metadata={}
    )
    clock = time.perf_counter
    spent = 0.0
    for i, (t, state, cmd) in enumerate(ticks):
        t0 = clock()
        log.tick(t, state, cmd)
        spent += clock() - t0
        if i % STEP_EVERY == 0:  # not timed, but part of the file's size
            pose = (state.pos[0], state.pos[1], 0.0)
            log.step(t, (0.3, 0.0, 0.1), (0.3, 0.0, 0.1), pose, pose, (0.0, 0.0, 0.0))
    log.close("done")
    return spent / len(ticks) * 1e6, path.stat().st_size / 1e6 / (seconds / 60.0)


def bench_sim(seconds: float, directory: Path) -> None:
    """The real simulated loop without and with logging: real-time factor and tick() cost."""
    from trotcli.backends import engine_robot
    from trotcli.backends.pybullet_sim import PyBulletBackend
    from trotcli.control.controller import Controller

    robot = engine_robot(a1(), "pybullet")  # the gains PyBullet's model needs
    backend = PyBulletBackend(robot, seed=0)
    controller = Controller(robot)
    n = round(seconds * RATE)
    path = directory / "sim.mcap"
    for logged in (False, True):
        log = None
        if logged:
            log = LogWriter(
                path, robot=robot, mission_path="m.yaml", mission_text="", config={}, metadata={}
            )
        state = backend.reset()
        controller.reset()
        spent = 0.0
        start = time.perf_counter()
        for i in range(n):
            t = i / RATE
            cmd = controller.tick(t, state, (0.4, 0.0, 0.2))
            if log is not None:
                t0 = time.perf_counter()
                log.tick(t, state, cmd)
                spent += time.perf_counter() - t0
            state = backend.step(cmd)
        wall = time.perf_counter() - start
        line = f"sim loop {'with' if logged else 'without'} log: {seconds / wall:.1f}x real time"
        if log is not None:
            log.close("done")
            mb = path.stat().st_size / 1e6 / (seconds / 60.0)
            line += f", tick() {spent / n * 1e6:.1f} µs, {mb:.1f} MB/min"
        print(line)
    backend.close()


def main() -> None:
    parser = argparse.ArgumentParser(description="What logging costs.")
    parser.add_argument("--seconds", type=float, default=60.0, help="robot time to log (s)")
    parser.add_argument("--sim", action="store_true", help="also time the PyBullet loop")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as d:
        us, mb = bench_synthetic(args.seconds, Path(d))
        print(f"synthetic {args.seconds:g} s: tick() {us:.1f} µs, {mb:.1f} MB/min")
        if args.sim:
            bench_sim(args.seconds, Path(d))


if __name__ == "__main__":
    main()
