"""What the paired benchmarks (ab.py, bench_engines.py) share: reading each side's result line.

A side that dies closes its ends of the token pipes, so the other one reads end-of-file, runs
on, and dies of a broken pipe: the side to blame is the one that died of something else.
"""

from __future__ import annotations

import subprocess


def stderr_tail(err) -> str:
    err.seek(0)
    lines = [x for x in err.read().splitlines() if x.strip()]
    return lines[-1] if lines else ""


def result_lines(procs: list[subprocess.Popen], errs: list, names: list[str], fields: int):
    """Each side's result line split into ``fields`` words, or SystemExit naming the side that
    failed and its last line on stderr."""
    out = [p.stdout.readline().split() for p in procs]
    if all(len(words) == fields for words in out):
        return out
    for p in procs:
        p.wait()
    tails = [stderr_tail(err) for err in errs]
    failed = [i for i, words in enumerate(out) if len(words) != fields]
    blame = next((i for i in failed if "BrokenPipeError" not in tails[i]), failed[0])
    why = tails[blame] or f"exit code {procs[blame].returncode}"
    raise SystemExit(f"the {names[blame]} side ended without a result: {why}")
