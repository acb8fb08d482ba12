"""Benchmark: A/B of two source trees on the headless lemniscate, taking turns.

    git worktree add /tmp/base main
    python benchmarks/ab.py /tmp/base . [--pairs 3] [--turn 50] [--log A,B] [--python A,B]
                                        [--engine pybullet|mujoco]

Runs one process per side, each from its own tree. They take turns every ``--turn`` control
ticks, passing a token through a pipe, and each times only its own turns. A drift in the
machine's speed (this shared VM moves by 10-40 % within minutes) then hits both sides alike:
two identical trees come out within about 3 % of each other, where back-to-back runs differ
by 10 % or more. ``--log yes,no`` logs side A and not side B (default: both log).
``--python A,B`` runs each side under its own interpreter (each with trot's dependencies
installed; default: this one for both), e.g. ``--python .venv/bin/python,/tmp/sysvenv/bin/python``
with the same tree twice, to compare CPython builds. ``--engine mujoco`` runs both sides on
MuJoCo (with its gains, as ``trot run --backend mujoco`` does; default PyBullet), where the
per-tick work common to both engines is a larger share of the tick.
Prints each pair's real-time factors and the median ratio B/A.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _sides import result_lines


def child(root: str, log: bool, rfd: int, wfd: int, turn: int, engine: str) -> None:
    sys.path.insert(0, root)
    from trotcli.log.runlog import log_path, open_run_log
    from trotcli.mission import load_mission
    from trotcli.runner import mission_t_zero, run

    if engine == "pybullet":
        from trotcli.backends.pybullet_sim import PyBulletBackend as Backend

        mission = load_mission(Path(root) / "missions" / "lemniscate.yaml")
    else:
        from trotcli.backends import engine_class

        Backend = engine_class(engine)
        mission = load_mission(Path(root) / "missions" / "lemniscate.yaml", engine=engine)
    active, start, ticks = [0.0], [0.0], [0]

    def take() -> None:
        os.read(rfd, 1)
        start[0] = time.perf_counter()

    def give() -> None:
        active[0] += time.perf_counter() - start[0]
        os.write(wfd, b"x")

    step = Backend.step

    def taking_turns(self, cmd):
        ticks[0] += 1
        if ticks[0] % turn == 0:
            give()
            take()
        return step(self, cmd)

    Backend.step = taking_turns
    with tempfile.TemporaryDirectory() as tmp:
        be = Backend(mission.robot)
        w = None
        if log:
            path = log_path(Path(tmp), mission.name)
            t0 = mission_t_zero(mission)
            w = open_run_log(path, mission, t_zero=t0, backend="sim", seed=0)
        take()
        res = run(mission, be, log=w)
        if w is not None:
            w.close("done")
        give()
        print(f"{res.t_robot / active[0]:.4f}", flush=True)
    os.set_blocking(rfd, False)
    while True:  # keep passing the token until the other side is done and we are killed
        time.sleep(0.001)
        try:
            if os.read(rfd, 1):
                os.write(wfd, b"x")
        except BlockingIOError:
            pass
        except OSError:
            return


def pair(
    a: str, b: str, logs: tuple[bool, bool], turn: int, pythons: tuple[str, str], engine: str
) -> tuple[float, float]:
    a2b = os.pipe()
    b2a = os.pipe()
    sides = [(a, logs[0], b2a[0], a2b[1], pythons[0]), (b, logs[1], a2b[0], b2a[1], pythons[1])]
    errs = [tempfile.TemporaryFile("w+") for _ in sides]  # noqa: SIM115 (closed below)
    procs = [
        subprocess.Popen(
            [py, __file__, "--child", root, str(int(log)), str(r), str(w), str(turn), engine],
            pass_fds=(r, w),
            stdout=subprocess.PIPE,
            stderr=err,
            text=True,
        )
        for (root, log, r, w, py), err in zip(sides, errs, strict=True)
    ]
    os.write(b2a[1], b"x")  # A goes first
    # the children hold the pipes now: a side that dies closes its ends, so the other one
    # reads end-of-file instead of waiting for a token forever
    for fd in (*a2b, *b2a):
        os.close(fd)
    try:
        (ra,), (rb,) = result_lines(procs, errs, ["A", "B"], 1)
    finally:
        for p in procs:
            p.kill()
            p.wait()
        for err in errs:
            err.close()
    return float(ra), float(rb)


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        root, log, r, w, turn, engine = sys.argv[2:8]
        child(root, log == "1", int(r), int(w), int(turn), engine)
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("a", help="source tree of side A")
    ap.add_argument("b", help="source tree of side B")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--turn", type=int, default=50, help="control ticks per turn")
    ap.add_argument("--log", default="yes,yes", help="log on side A,B: yes or no each")
    ap.add_argument("--python", default="", help="interpreter of side A,B (default: this one)")
    ap.add_argument("--engine", default="pybullet", choices=("pybullet", "mujoco"))
    args = ap.parse_args()
    logs = tuple(v.strip() == "yes" for v in args.log.split(","))
    if len(logs) != 2:
        ap.error("--log takes two values, A,B")
    pythons = tuple(args.python.split(",")) if args.python else (sys.executable,) * 2
    if len(pythons) != 2:
        ap.error("--python takes two interpreters, A,B")
    a, b = (str(Path(x).resolve()) for x in (args.a, args.b))
    ratios = []
    for _ in range(args.pairs):
        ra, rb = pair(a, b, logs, args.turn, pythons, args.engine)
        ratios.append(rb / ra)
        print(f"A {ra:.2f}x  B {rb:.2f}x  B/A {rb / ra:.3f}", flush=True)
    print(
        f"{args.engine} lemniscate, taking turns every {args.turn} ticks: B/A median "
        f"{statistics.median(ratios):.3f} over {len(ratios)} pairs "
        f"(min {min(ratios):.3f}, max {max(ratios):.3f}); the real-time factors are lower "
        f"than in a run alone (each turn starts with cold caches), the ratio is the result"
    )


if __name__ == "__main__":
    main()
