"""The output folder of a sweep: ``cells/<id>.json`` for each finished cell (written to a
temporary file and renamed, so a cell is either saved whole or not at all), ``logs/<id>.mcap``
its log, and the sweep's own files beside them. ``--resume`` reads back the saved cells; a
cell without its JSON (the sweep was stopped while it ran) is run again, its log replaced."""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

CELL_SCHEMA = "trot.sweep.cell/1"


class Store:
    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.cells_dir = self.out / "cells"
        self.logs_dir = self.out / "logs"

    def create(self) -> None:
        self.cells_dir.mkdir(parents=True, exist_ok=True)
        self.logs_dir.mkdir(parents=True, exist_ok=True)

    def log_path(self, cell_id: str) -> Path:
        return self.logs_dir / f"{cell_id}.mcap"

    def saved_ids(self) -> set[str]:
        if not self.cells_dir.is_dir():
            return set()
        return {p.stem for p in self.cells_dir.glob("*.json")}

    def load(self, cell_id: str) -> dict | None:
        """A saved cell's result, or None (not saved, or not readable: run it again)."""
        try:
            doc = json.loads((self.cells_dir / f"{cell_id}.json").read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(doc, dict) or doc.get("schema") != CELL_SCHEMA:
            return None
        res = doc.get("result")
        return res if isinstance(res, dict) and res.get("id") == cell_id else None

    def forget(self, cell_id: str) -> None:
        """Before a cell runs: its half-written log from a stopped sweep goes."""
        with contextlib.suppress(FileNotFoundError):
            self.log_path(cell_id).unlink()

    def save(self, cell: dict, result: dict) -> None:
        write_json(self.cells_dir / f"{result['id']}.json",
                   {"schema": CELL_SCHEMA, "cell": cell, "result": result})  # fmt: skip


def clean(x: Any) -> Any:
    """JSON-safe: a non-finite number is null (a metric nothing measured)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {str(k): clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [clean(v) for v in x]
    return x


def write_json(path: Path, doc: dict) -> None:
    write_text(path, json.dumps(clean(doc), indent=1, allow_nan=False) + "\n")


def write_text(path: Path, text: str) -> None:
    """Write a file whole or not at all (a temporary file beside it, then renamed)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
