"""The end-of-run summary printed by `trot run`."""

from __future__ import annotations

from trotcli.analysis.tracking import tracking_stats
from trotcli.analysis.velocity import segment_results


def format_table(headers: list[str], rows: list[list[str]]) -> str:
    """A plain-text table, right-aligned numbers, left-aligned first column."""
    widths = [
        max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)
    ]

    def line(cells):
        first = cells[0].ljust(widths[0])
        rest = [c.rjust(w) for c, w in zip(cells[1:], widths[1:], strict=True)]
        return "  ".join([first, *rest]).rstrip()

    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(headers), sep, *(line(r) for r in rows)])


def _f(x: float, nd: int = 3) -> str:
    return "-" if x != x else f"{x:+.{nd}f}"  # NaN -> "-"


def format_run_summary(mission, result, backend: str) -> str:
    tr = result.trace
    rtf = result.t_robot / result.wall if result.wall > 0 else float("nan")
    head = (
        f"mission {mission.name} ({mission.kind}, {mission.duration:.1f} s) on {backend}: "
        f"{result.status} at t = {result.t_mission:.1f} s, {result.wall:.1f} s wall "
        f"({rtf:.1f}x real time)"
    )
    parts = [head]
    if mission.script is not None and len(tr.t):
        res = segment_results(mission.script.segments, tr.t, tr.v_body, tr.pose[:, :2])
        rows = []
        for r in res:
            c, a = r.commanded, r.achieved
            rows.append(
                [
                    r.name,
                    f"{r.duration:.1f}",
                    _f(c[0], 2),
                    _f(a[0]),
                    _f(c[1], 2),
                    _f(a[1]),
                    _f(c[2], 2),
                    _f(a[2]),
                    f"{r.distance:.2f}",
                ]
            )
        headers = [
            "segment",
            "dur s",
            "vx cmd",
            "vx got",
            "vy cmd",
            "vy got",
            "w cmd",
            "w got",
            "dist m",
        ]
        parts += [
            "",
            "steady state (second half of each held segment), body frame:",
            format_table(headers, rows),
        ]
    if mission.reference is not None and len(tr.t):
        stats = tracking_stats(tr.t, tr.X, tr.X_ref)
        rows = []
        names = {
            "x": "x (m)",
            "y": "y (m)",
            "yaw": "yaw (rad)",
            "cross": "cross-track (m)",
            "along": "along-track (m)",
        }
        for key, label in names.items():
            st = stats[key]
            rows.append(
                [
                    label,
                    f"{st.rms:.4f}",
                    f"{st.max:.4f}",
                    f"{st.t_max:.1f}",
                    f"{st.p95:.4f}",
                    f"{st.mean:+.4f}",
                ]
            )
        parts += [
            "",
            "tracking error of the tracked point, reference minus actual, whole mission:",
            format_table(["error", "rms", "max |e|", "at t s", "p95 |e|", "mean"], rows),
        ]
    return "\n".join(parts)
