"""Path-tracking metrics: per-axis and cross/along-track errors of the tracked point."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class ErrorStats:
    rms: float
    mean: float
    median: float
    std: float
    p95: float  # of |e|
    max: float  # of |e|
    t_max: float  # s, when |e| was largest

    @staticmethod
    def of(t: np.ndarray, e: np.ndarray) -> ErrorStats:
        """Statistics of the finite samples (a log's ticks after the mission ends, while the
        robot is damped down, have no reference)."""
        ok = np.isfinite(e)
        t, e = t[ok], e[ok]
        if len(e) == 0:
            nan = float("nan")
            return ErrorStats(nan, nan, nan, nan, nan, nan, nan)
        a = np.abs(e)
        i = int(np.argmax(a))
        return ErrorStats(
            rms=float(np.sqrt(np.mean(e * e))),
            mean=float(np.mean(e)),
            median=float(np.median(e)),
            std=float(np.std(e)),
            p95=float(np.percentile(a, 95)),
            max=float(a[i]),
            t_max=float(t[i]),
        )


def tracking_errors(t: np.ndarray, X: np.ndarray, X_ref: np.ndarray) -> dict[str, np.ndarray]:
    """Error time series, reference minus actual: x, y, yaw (wrapped), the position error's
    length (``position``, m: the translation error evo's APE reports), and the position error
    split along the reference's direction of travel (along-track, + = robot behind) and across
    it (cross-track, + = robot to the right of the path)."""
    e = X_ref - X
    e[:, 2] = wrap(e[:, 2])
    d = np.gradient(X_ref[:, :2], axis=0) if len(t) > 1 else np.zeros((len(t), 2))
    heading = np.arctan2(d[:, 1], d[:, 0])
    still = np.hypot(d[:, 0], d[:, 1]) < 1e-9
    if still.any():  # at rest (soft start/stop): keep the last direction of travel
        idx = np.where(~still, np.arange(len(t)), 0)
        np.maximum.accumulate(idx, out=idx)
        first = np.argmax(~still) if (~still).any() else 0
        idx[idx == 0] = first
        heading = heading[idx]
    c, s = np.cos(heading), np.sin(heading)
    along = c * e[:, 0] + s * e[:, 1]
    cross = s * e[:, 0] - c * e[:, 1]
    return {
        "x": e[:, 0],
        "y": e[:, 1],
        "yaw": e[:, 2],
        "position": np.hypot(e[:, 0], e[:, 1]),
        "along": along,
        "cross": cross,
    }


def tracking_stats(t, X, X_ref) -> dict[str, ErrorStats]:
    return {k: ErrorStats.of(t, v) for k, v in tracking_errors(t, X, X_ref).items()}
