"""Heatmaps of a sweep: a metric over two axes, each square green (pass) or red (fail) with
the metric's value written in it, one PNG per mission (and per value of any other axis)."""

from __future__ import annotations

import re
from pathlib import Path

from trotcli.sweep.cells import Cell
from trotcli.sweep.spec import WORST, Sweep
from trotcli.sweep.verdict import Verdict

PASS_RGB, FAIL_RGB, NONE_RGB = (0.62, 0.85, 0.6), (0.93, 0.55, 0.52), (0.85, 0.85, 0.85)


def _dim(c: Cell, name: str):
    return c.engine if name == "engine" else c.values.get(name)


def plans(sweep: Sweep, cells: list[Cell]) -> list[tuple[str, str, str, int]]:
    """(x, y, metric, grid) of every heatmap: the sweep's `heatmap:`, else each grid that
    varies exactly two things (its grid axes with more than one value, and the engine)."""
    out = []
    for g, axes in enumerate(sweep.grids):
        mine = [c for c in cells if c.grid == g]
        if sweep.heatmap is not None:
            h = sweep.heatmap
            if all(len({repr(_dim(c, n)) for c in mine}) > 1 for n in (h.x, h.y)):
                out.append((h.x, h.y, h.metric, g))
            continue
        # grid axes only: random draws are points, not rows and columns
        names = [
            a.name for a in axes if a.kind == "grid" and a.name != "seed" and len(a.values) > 1
        ]
        if "engine" not in names and len({c.engine for c in mine}) > 1:
            names.append("engine")
        if len(names) == 2:
            out.append((names[0], names[1], WORST, g))
    return out


def _value(c: Cell, results: dict, verdicts: dict[str, Verdict], metric: str) -> float | None:
    if c.id not in verdicts:
        return None
    if metric == WORST:
        return verdicts[c.id].worst
    v = (results[c.id].get("metrics") or {}).get(metric)
    return float(v) if isinstance(v, int | float) else None


def write_heatmaps(
    sweep: Sweep, cells: list[Cell], results: dict, verdicts: dict[str, Verdict], out: Path
) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for x, y, metric, g in plans(sweep, cells):
        groups: dict[tuple, list[Cell]] = {}
        for c in cells:
            if c.grid != g:
                continue
            rest = tuple((k, v) for k, v in c.values.items() if k not in (x, y))
            rest += (("engine", c.engine),) if "engine" not in (x, y) else ()
            groups.setdefault((c.mission_label, c.mission_name, rest), []).append(c)
        for (_, name, rest), group in groups.items():
            xs = list(dict.fromkeys(_dim(c, x) for c in group))
            ys = list(dict.fromkeys(_dim(c, y) for c in group))
            if all(isinstance(v, int | float) for v in xs):
                xs.sort()
            if all(isinstance(v, int | float) for v in ys):
                ys.sort()
            colours = [[NONE_RGB] * len(xs) for _ in ys]
            text = [[""] * len(xs) for _ in ys]
            for i, yv in enumerate(ys):
                for j, xv in enumerate(xs):
                    here = [c for c in group if _dim(c, x) == xv and _dim(c, y) == yv]
                    ran = [c for c in here if c.id in verdicts]
                    if not ran:
                        text[i][j] = "not run"
                        continue
                    ok = all(verdicts[c.id].passed for c in ran)  # every seed must pass
                    vals = [
                        v
                        for v in (_value(c, results, verdicts, metric) for c in ran)
                        if v is not None
                    ]
                    colours[i][j] = PASS_RGB if ok else FAIL_RGB
                    shown = f"{max(vals):.3g}" if vals else "—"  # the worst seed
                    text[i][j] = f"{shown}\n{'PASS' if ok else 'FAIL'}"
            fig, ax = plt.subplots(figsize=(1.3 * len(xs) + 2.2, 0.9 * len(ys) + 1.8))
            ax.imshow(colours, origin="lower", aspect="auto")
            # white lines between the squares: neighbours of one colour stay apart
            ax.set_xticks([j - 0.5 for j in range(1, len(xs))], minor=True)
            ax.set_yticks([i - 0.5 for i in range(1, len(ys))], minor=True)
            ax.grid(which="minor", color="white", linewidth=2)
            ax.tick_params(which="minor", length=0)
            for i in range(len(ys)):
                for j in range(len(xs)):
                    ax.text(j, i, text[i][j], ha="center", va="center", fontsize=9)
            ax.set_xticks(range(len(xs)), [str(v) for v in xs])
            ax.set_yticks(range(len(ys)), [str(v) for v in ys])
            ax.set_xlabel(x)
            ax.set_ylabel(y)
            what = "worst threshold use (value / max)" if metric == WORST else metric
            extra = ", ".join(f"{k}={v}" for k, v in rest)
            ax.set_title(f"{name}{f' ({extra})' if extra else ''}\n{what}", fontsize=10)
            fig.tight_layout()
            slug = re.sub(
                r"[^A-Za-z0-9._=-]+", "_", "-".join([name, x, y, *(f"{k}={v}" for k, v in rest)])
            )
            path = out / f"heatmap-{slug[:150]}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
    return written
