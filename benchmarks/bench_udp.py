"""Benchmark: the A1 wire codec's cost, and the 500 Hz UDP loop's timing against the emulator.

    python benchmarks/bench_udp.py [--seconds 10] [--emulator process|thread] [--frames N]

1. encode + decode per frame (median µs): the client's encode_joint_command and
   decode_lowstate_fast, and the emulator's encode_lowstate_from.
2. The control loop over loopback (127.0.0.1 only): the emulator (`trot sim-robot`, in a
   separate process by default, as the robot is a separate computer; or in a thread of this
   one, sharing the GIL), UdpBackend, the controller and the safety layer standing the robot up
   and trotting in place. Prints the loop period's error against 2 ms (median, p99 and max of
   |error|), overruns, stale cycles and the largest state age.

Not a test: these machines are shared and noisy, so read the numbers next to each other, not
against a hard threshold.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import subprocess
import sys
import time
from pathlib import Path

from trotcli.backends.udp import UdpBackend
from trotcli.backends.unitree_wire import (
    decode_lowstate_fast,
    encode_joint_command,
    encode_lowstate_from,
)
from trotcli.control.controller import Controller
from trotcli.robot import load_robot, with_overrides
from trotcli.safety import Safety

ROOT = Path(__file__).resolve().parents[1]
HOST = "127.0.0.1"  # never anything else


def codec_us(n: int) -> dict[str, float]:
    """Median µs per frame, timed in batches of 100 (the clock's cost amortised)."""
    q = [0.0, 0.8, -1.6] * 4
    dq = [0.01 * i for i in range(12)]
    kp, kd, tau = [50.0] * 12, [5.0] * 12, [0.1 * i - 0.6 for i in range(12)]
    state = encode_lowstate_from(
        q, dq, tau, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.1), (0.0, 0.0, 9.81), (0.0, 0.0, 0.0),
        (60, 70, 80, 90), 123456,
    )  # fmt: skip
    perf = time.perf_counter_ns
    batch = 100

    def timed(fn) -> float:
        samples = []
        for _ in range(max(1, n // batch)):
            t0 = perf()
            for _ in range(batch):
                fn()
            samples.append((perf() - t0) / batch / 1000.0)
        return statistics.median(samples)

    enc = timed(lambda: encode_joint_command(q, dq, kp, kd, tau))
    dec = timed(lambda: decode_lowstate_fast(state))
    both = timed(lambda: (encode_joint_command(q, dq, kp, kd, tau), decode_lowstate_fast(state)))
    emu = timed(
        lambda: encode_lowstate_from(
            q,
            dq,
            tau,
            (1.0, 0.0, 0.0, 0.0),
            (0.0, 0.0, 0.1),
            (0.0, 0.0, 9.81),
            (0.0, 0.0, 0.0),
            (60, 70, 80, 90),
            123456,
        )  # fmt: skip
    )
    return {"encode": enc, "decode": dec, "encode+decode": both, "emulator encode": emu}


def start_process_emulator(seconds: float):
    """`trot sim-robot` in a child process on an ephemeral loopback port; (address, process)."""
    code = "from trotcli.cli.sim_robot import sim_robot_cmd; sim_robot_cmd()"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "--host", HOST, "--port", "0", "--duration", f"{seconds}"],
        stdout=subprocess.PIPE,
        text=True,
    )
    line = proc.stdout.readline()  # "A1 emulator on 127.0.0.1:PORT (PyBullet, 500 Hz); ..."
    if not line.startswith("A1 emulator on "):
        proc.kill()
        raise SystemExit(f"the emulator did not start: {line!r}")
    host, port = line.split()[3].split(":")
    assert host == HOST
    return (host, int(port)), proc


def loop_timing(seconds: float, where: str) -> None:
    robot = with_overrides(load_robot(ROOT / "robots" / "a1.yaml"), None, None)
    c = dataclasses.replace(robot.controller, t_limp=0.2, t_stand=1.0, t_hold=0.3)
    robot = dataclasses.replace(robot, controller=c)
    emu = proc = None
    if where == "process":
        addr, proc = start_process_emulator(seconds + 5.0)
    else:
        from trotcli.backends.emulator import Emulator

        emu = Emulator(robot, host=HOST, port=0).start()
        addr = emu.address
    be = UdpBackend(robot, robot_addr=addr, local_addr=(HOST, 0), close_damping=0.0)
    ctrl, safety = Controller(robot), Safety(robot)
    dt = c.dt
    periods, work = [], []
    try:
        state = be.reset()
        prev = time.monotonic()
        for k in range(int(seconds / dt)):
            t = k * dt
            t0 = time.perf_counter()
            cmd = safety.filter(t, ctrl.tick(t, state), state, be.state_age)
            work.append(time.perf_counter() - t0)
            state = be.step(cmd)
            now = time.monotonic()
            periods.append(now - prev)
            prev = now
        st = be.stats()
    finally:
        be.close()
        if emu is not None:
            emu.stop()
        if proc is not None:
            proc.terminate()
            proc.wait(5)
    err = sorted(abs(p - dt) * 1e6 for p in periods)
    signed = statistics.median((p - dt) * 1e6 for p in periods)
    w = sorted(x * 1e6 for x in work)
    print(
        f"500 Hz loop over loopback, emulator in a {where}, {seconds:g} s ({len(periods)} cycles)"
    )
    print(
        f"  period error |T - 2 ms|: median {statistics.median(err):.1f} µs, "
        f"p99 {err[int(0.99 * (len(err) - 1))]:.1f} µs, max {err[-1]:.1f} µs "
        f"(signed median {signed:+.1f} µs)"
    )
    print(
        f"  controller + safety per tick: median {statistics.median(w):.1f} µs, "
        f"p99 {w[int(0.99 * (len(w) - 1))]:.1f} µs"
    )
    print(
        f"  overruns {st['overruns']}, stale cycles {st['stale_cycles']} "
        f"({100 * st['stale_cycles'] / max(1, st['cycles']):.1f} %), max state age "
        f"{1e3 * st['max_state_age']:.2f} ms, received {st['received']}/{st['sent']} sent, "
        f"safety {safety.state}{' (' + safety.fault.reason + ')' if safety.fault else ''}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="loop run time (s)")
    ap.add_argument("--emulator", choices=("process", "thread"), default="process")
    ap.add_argument("--frames", type=int, default=20000, help="frames per codec timing")
    args = ap.parse_args()
    for name, us in codec_us(args.frames).items():
        print(f"{name:>16}: {us:6.2f} µs/frame (median)")
    loop_timing(args.seconds, args.emulator)


if __name__ == "__main__":
    main()
