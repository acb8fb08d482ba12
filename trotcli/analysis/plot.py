"""`trot analyze --plot`: top view, tracking errors and command vs measured velocity."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trotcli.analysis.metrics import RunData, unmeasured_as_nan
from trotcli.analysis.tracking import tracking_errors


def plot_runs(runs: list[tuple[str, RunData]], path: Path) -> None:
    """One PNG: a column of panels, every run overlaid."""
    import matplotlib

    matplotlib.use("Agg")  # files only: never a window, never a prompt
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        4, 1, figsize=(9, 14), gridspec_kw={"height_ratios": [3, 1.3, 1.3, 1.3]}
    )
    top, err, vel, yaw = axes
    for name, d in runs:
        d = unmeasured_as_nan(d)  # not drawn as the zeros a backend reports for them
        top.plot(d.xy[:, 0], d.xy[:, 1], lw=0.8, alpha=0.5, label=f"{name}: trunk")
        if np.isfinite(d.X).any():
            top.plot(d.X_ref[:, 0], d.X_ref[:, 1], "k--", lw=1.0, label=f"{name}: reference")
            top.plot(d.X[:, 0], d.X[:, 1], lw=1.2, label=f"{name}: tracked point")
            e = tracking_errors(d.t, d.X, d.X_ref)
            err.plot(d.t, e["x"], lw=0.8, label=f"{name}: e_x")
            err.plot(d.t, e["y"], lw=0.8, label=f"{name}: e_y")
            err.plot(d.t, e["cross"], lw=0.8, label=f"{name}: cross-track")
            yaw.plot(d.t, e["yaw"], lw=0.8, label=f"{name}: e_yaw")
        for i, (axis, unit) in enumerate((("vx", "m/s"), ("vy", "m/s"), ("omega", "rad/s"))):
            (line,) = vel.plot(
                d.t, d.v_body[:, i], lw=0.6, alpha=0.7, label=f"{name}: {axis} measured ({unit})"
            )
            vel.plot(
                d.t,
                d.u[:, i],
                "--",
                color=line.get_color(),
                lw=1.2,
                label=f"{name}: {axis} command",
            )
    top.set_aspect("equal", adjustable="datalim")
    top.set(title="top view", xlabel="x (m)", ylabel="y (m)")
    err.set(title="position error, reference minus actual", ylabel="m")
    yaw.set(title="yaw error", ylabel="rad", xlabel="mission time (s)")
    vel.set(title="command U vs measured (body frame)", ylabel="m/s, rad/s")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
