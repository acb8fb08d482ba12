"""No cyclic garbage collection inside a real-time loop.

A full collection walks every object in the process: 38 ms in a process that has imported
Rerun, matplotlib and pytest, more than the A1's 30 ms watchdog. The 500 Hz loops (the runner,
the emulator) make no reference cycles, so reference counting frees all they allocate, and
the collector can stay off while they run. Loops may nest or overlap in threads (an emulator
thread beside a runner): the collector comes back on when the last of them ends, and only if
it was on before the first began.
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_lock = threading.Lock()
_depth = 0
_was_on = False


@contextmanager
def gc_paused() -> Iterator[None]:
    """Disable the cyclic collector for the duration of the block (process-wide)."""
    global _depth, _was_on
    with _lock:
        if _depth == 0:
            _was_on = gc.isenabled()
            gc.disable()
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0 and _was_on:
                gc.enable()
