"""The progress of a long sweep on stderr: cells done of all, failing so far, and an ETA
from the rate cells have finished at (on a terminal one line, rewritten; else a line each)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


def _dur(s: float) -> str:
    s = int(round(s))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    return f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s"


class Progress:
    def __init__(self, total: int, done: int = 0, failed: int = 0, *,
                 stream: TextIO | None = None, quiet: bool = False) -> None:  # fmt: skip
        self.total, self.done, self.failed = total, done, failed
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.tty = self.stream.isatty()
        self._first = done  # done before this process started (resumed): not in the rate
        self._t0 = time.monotonic()

    def eta(self) -> float | None:
        ran = self.done - self._first
        if ran <= 0:
            return None
        return (time.monotonic() - self._t0) / ran * (self.total - self.done)

    def line(self, last: str = "") -> str:
        eta = self.eta()
        left = "ETA " + (_dur(eta) if eta is not None else "?")
        width = len(str(self.total))
        text = f"[{self.done:>{width}}/{self.total}] {self.failed} failing, {left}"
        return f"{text}  {last}" if last else text

    def update(self, passed: bool, label: str) -> None:
        self.done += 1
        self.failed += 0 if passed else 1
        if self.quiet:
            return
        mark = "PASS" if passed else "FAIL"
        if self.tty:
            self.stream.write("\r\x1b[K" + self.line(f"{mark} {label}")[:200])
        else:
            self.stream.write(self.line(f"{mark} {label}") + "\n")
        self.stream.flush()

    def finish(self) -> None:
        if self.tty and not self.quiet and self.done:
            self.stream.write("\n")
            self.stream.flush()
