"""The progress bar printed by a thread of its own, so the control loop never writes to a tty.

A write to stderr blocks when the terminal does: Ctrl-S (XOFF) in it, an SSH session whose
window is full, a pager that stopped reading. In the 500 Hz loop that would stop the robot's
commands with it. The loop only stores the latest (t, total) here, two attribute writes; the
thread prints it at 10 Hz of wall time and is the only one that can block.
"""

from __future__ import annotations

import contextlib
import threading

from trotcli import rt
from trotcli.cli.common import Progress

PERIOD = 0.1  # s of wall time between redraws


class LiveProgress:
    """Call it like a :class:`Progress` (``(t, total)``) from the loop; :meth:`close` draws
    the last value and ends the line. With the bar disabled, no thread is started."""

    def __init__(self, progress: Progress) -> None:
        self.progress = progress
        self._latest: tuple[float, float] | None = None
        self._drawn: tuple[float, float] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if progress.enabled:
            self._thread = threading.Thread(target=self._run, name="progress", daemon=True)
            self._thread.start()

    def __call__(self, t: float, total: float) -> None:
        self._latest = (t, total)  # one reference swap: the thread reads it whole

    def _draw(self) -> None:
        latest = self._latest
        if latest is None or latest == self._drawn or not self.progress.enabled:
            return
        try:
            self.progress(*latest)
        except OSError:  # the terminal went away (SIGHUP follows): the run must go on
            self.progress.enabled = False
        self._drawn = latest

    def _run(self) -> None:
        rt.helper_thread()
        while not self._stop.wait(PERIOD):
            self._draw()

    def close(self, timeout: float = 1.0) -> None:
        """Stop the thread (waiting at most ``timeout`` s for a terminal that blocks: then
        the bar is left as it is), draw the last value and end the line."""
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join(timeout)
        if self._thread.is_alive():
            return
        self._thread = None
        self._draw()
        with contextlib.suppress(OSError):
            self.progress.close()
