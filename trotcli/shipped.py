"""Where the robots and missions that ship with trot are: inside the installed package.

The repository's top-level ``robots/`` and ``missions/`` are the one source; building a wheel
copies them into ``trotcli/data/`` (setup.py), so an installed trot finds them through its
package. A checkout (or an editable install, which maps the package onto the source tree)
has no copy and reads the top-level folders themselves.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

KINDS = ("robots", "missions")
_CHECKOUT = Path(__file__).resolve().parents[1]


def shipped_dir(kind: str) -> Path:
    """The folder of shipped ``robots`` or ``missions`` (the package's copy, else the
    checkout's)."""
    if kind not in KINDS:
        raise ValueError(kind)
    packaged = Path(str(files("trotcli") / "data" / kind))
    return packaged if packaged.is_dir() else _CHECKOUT / kind


def shipped_missions() -> dict[str, Path]:
    """Shipped missions by name (the file's stem), in name order."""
    d = shipped_dir("missions")
    found = d.glob("*.yaml") if d.is_dir() else []
    return dict(sorted((p.stem, p) for p in found))
