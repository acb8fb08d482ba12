"""Random draws for the disturbances: one independent stream per disturbance, from the run's seed.

Each stream is keyed by the disturbance's name (a CRC, stable across processes and Python
versions), so adding a disturbance, or drawing more from one, never changes another's draws.
"""

from __future__ import annotations

import zlib

import numpy as np


def stream(seed: int, name: str) -> np.random.Generator:
    """The generator of disturbance ``name`` in a run with ``seed``; the same every call."""
    key = zlib.crc32(name.encode())
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed & 0xFFFFFFFF, key])))
