"""Benchmark: the Python around MuJoCo's physics in one control tick, part by part.

    python benchmarks/bench_mujoco_tick.py [--ticks 3000] [--repeats 7]

Trots the lemniscate's robot (MuJoCo gains) for 3 s, then times, each over ``--ticks`` calls
and as the best of ``--repeats`` (a neighbour on a shared VM only slows a call down): the
backend's state read, its whole step (physics included), the two ``mj_step``s alone, the
controller tick and the safety layer's filter. Prints µs per call. The step minus the
physics minus the state read is the backend's own Python (the actuator writes).
"""

from __future__ import annotations

import argparse
import timeit
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()

    import mujoco

    from trotcli.backends import make_sim
    from trotcli.control.controller import Controller
    from trotcli.mission import load_mission
    from trotcli.safety import Safety

    mission = load_mission(ROOT / "missions" / "lemniscate.yaml", engine="mujoco")
    be = make_sim("mujoco", mission.robot)
    state = be.reset()
    ctrl, guard = Controller(mission.robot), Safety(mission.robot)
    u = (0.3, 0.0, 0.2)
    t = 0.0
    for k in range(1500):  # stand up, then trot: four feet on the ground, plans in use
        t = k * mission.robot.controller.dt
        cmd = guard.filter(t, ctrl.tick(t, state, u), state, 0.0)
        state = be.step(cmd)
    wish = ctrl.tick(t, state, u)

    def best(f, *a) -> float:
        n = args.ticks
        return min(timeit.repeat(lambda: f(*a), number=n, repeat=args.repeats)) / n * 1e6

    rows = [
        ("backend state read", best(be.state)),
        ("backend step (physics and state read included)", best(be.step, cmd)),
        ("mj_step x substeps (the physics alone)", best(mujoco.mj_step, be.m, be.d, be.substeps)),
        ("controller tick", best(ctrl.tick, t, state, u)),
        ("safety filter", best(guard.filter, t, wish, state, 0.0)),
    ]
    for name, us in rows:
        print(f"{us:7.2f} us  {name}")
    be.close()


if __name__ == "__main__":
    main()
