"""Benchmark: what loading a hostile or a largest-legal mission costs (issue 10, items 2, 10).

    python benchmarks/bench_loading.py [--repeat 5]

Each case is loaded in this process with trotcli.mission.load_mission (the loader `validate`,
`run` and `check` use), --repeat times; prints the median and the largest wall time and the
process's peak resident memory at the end. The refusals should take milliseconds; the
largest legal files (256 KiB of waypoints, a day-long curve) well under a second.

Not a test: these machines are shared and noisy, so read the numbers next to each other.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time
from pathlib import Path

from trotcli.mission import load_mission
from trotcli.yamlfile import MAX_BYTES, InputError


def alias_bomb(levels: int) -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + f"\nkind: velocity\nsegments: [{{duration: *a{levels}}}]\n"


def waypoints_near(limit: int) -> str:
    head = "kind: waypoints\nspeed: 0.3\ncorner_radius: 0.4\nwaypoints:\n"
    rows, i = [], 0
    while True:
        row = (
            f"  - [{2.0 * (i // 2):.1f}, {2.0 * (i % 2 if (i // 2) % 2 == 0 else 1 - i % 2):.1f}]\n"
        )
        if len(head) + sum(map(len, rows)) + len(row) > limit or i >= 9_999:
            return head + "".join(rows)
        rows.append(row)
        i += 1


CASES = {
    "alias bomb 9x9 (574 B)": alias_bomb(9),
    "alias bomb, 5 levels (59 049 values)": alias_bomb(4),
    "alias bomb, 4 levels (6561 values: loads, error shortened)": alias_bomb(3),
    "5000 levels of [": "kind: velocity\nsegments: " + "[" * 5000 + "]" * 5000 + "\n",
    "laps: 1e6": "kind: curve\ncurve: {type: circle, radius: 1, period: 40, laps: 1e6}\n",
    "duration: 1e9": "kind: velocity\nsegments: [{duration: 1e9}]\n",
    "waypoint .nan": "kind: waypoints\nspeed: 0.3\nwaypoints: [[0, 0], [.nan, 1], [2, 2]]\n",
    "a day of circle laps (2000 x 40 s)": (
        "kind: curve\ncurve: {type: circle, radius: 1.5, period: 40, laps: 2000}\n"
    ),
    "a 22 h straight line at 1 cm/s": (
        "kind: curve\ncurve: {type: line, start: [0, 0], end: [800, 0], speed: 0.01}\n"
    ),
    "the largest waypoint file (just under 256 KiB)": waypoints_near(MAX_BYTES),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        big = Path(d) / "big.yaml"
        with open(big, "wb") as f:
            f.truncate(50 * 1024 * 1024)
        files = {"50 MB file (sparse)": big, "/dev/zero": Path("/dev/zero")}
        for name, text in CASES.items():
            p = Path(d) / f"case{len(files)}.yaml"
            p.write_text(text)
            files[name] = p
        print(f"{'case':58s} {'median ms':>10s} {'max ms':>8s}  result")
        for name, p in files.items():
            times, result = [], ""
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                try:
                    m = load_mission(p)
                    result = f"ok, {m.duration:.0f} s"
                except InputError as exc:
                    result = f"{len(str(exc))} chars: {str(exc).split(': ', 1)[1][:50]}"
                times.append(time.perf_counter() - t0)
            print(
                f"{name:58s} {1e3 * statistics.median(times):10.1f} {1e3 * max(times):8.1f}"
                f"  {result}"
            )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak resident memory of this process: {peak:.0f} MB")


if __name__ == "__main__":
    main()
