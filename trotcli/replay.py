"""`trot replay`: re-run a log's mission (is the simulator deterministic?), or drive the
simulator open-loop with a log's recorded joint commands (what would the sim have done?)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from trotcli.control.types import JointCommand
from trotcli.log import read_log
from trotcli.log.runlog import log_path, open_run_log
from trotcli.log.schemas import TICK
from trotcli.mission.load import mission_from_text
from trotcli.robot import robot_from_dict
from trotcli.runner import mission_t_zero
from trotcli.simulate import simulate


@dataclass
class Comparison:
    identical: bool
    compared: int  # ticks compared
    lengths: tuple[int, int]
    first: tuple[float, str, float] | None  # (t, field, largest difference there)


def _mission_of(d):
    robot = robot_from_dict(d.config["robot"])
    return mission_from_text(d.mission_text, d.mission_name or "mission.yaml", robot)


def compare_ticks(a, b) -> Comparison:
    """Are two logs' tick streams (state and command, every field) exactly equal?"""
    n = min(len(a.t), len(b.t))
    first = None
    worst_k = n
    for f in TICK.fields:
        x, y = getattr(a, f.name)[:n], getattr(b, f.name)[:n]
        x2 = x.reshape(n, -1).astype(float)
        y2 = y.reshape(n, -1).astype(float)
        same = (x2 == y2) | (np.isnan(x2) & np.isnan(y2))
        bad = np.where(~same.all(axis=1))[0]
        if len(bad) and bad[0] < worst_k:
            k = int(bad[0])
            worst_k = k
            first = (float(a.t[k]), f.name, float(np.nanmax(np.abs(x2[k] - y2[k]))))
    identical = first is None and len(a.t) == len(b.t)
    return Comparison(identical, n, (len(a.t), len(b.t)), first)


def replay_mission(src: Path, out_dir: Path) -> tuple[Path, Comparison, str]:
    """Re-run the logged mission with the logged robot, configuration and seed."""
    d = read_log(src)
    m = _mission_of(d)
    seed = int(d.metadata.get("seed") or 0)
    dst = log_path(out_dir, f"{m.name}-replay")
    log = open_run_log(
        dst,
        m,
        t_zero=mission_t_zero(m),
        backend="sim",
        seed=seed,
        replay_of=str(src),
        replay="mission",
    )
    res = None
    try:
        res = simulate(m, seed=seed, log=log)
    finally:
        log.close(res.reason or res.status if res is not None else "crashed")
    return dst, compare_ticks(d.ticks, read_log(dst).ticks), res.status


def replay_commands(src: Path, out_dir: Path) -> Path:
    """Drive the simulator open-loop with the logged joint commands, from the logged start.

    The new log has the original's mission, reference and command stream, so `trot analyze`
    compares the two directly.
    """
    from trotcli.backends.pybullet_sim import PyBulletBackend

    d = read_log(src)
    m = _mission_of(d)
    tk = d.ticks
    if len(tk) == 0:
        raise ValueError(f"{src}: no ticks to replay")
    seed = int(d.metadata.get("seed") or 0)
    dst = log_path(out_dir, f"{m.name}-commands")
    be = PyBulletBackend(m.robot, seed=seed)
    w, x, y, z = tk.quat[0]
    yaw0 = float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    state = be.reset((float(tk.pos[0, 0]), float(tk.pos[0, 1]), yaw0))
    t_zero = float(d.config.get("mission", {}).get("t_zero", mission_t_zero(m)))
    log = open_run_log(
        dst, m, t_zero=t_zero, backend="sim", seed=seed, replay_of=str(src), replay="commands"
    )
    log.event(0.0, "info", f"open-loop replay of the commands in {src}", "start")
    try:
        for i in range(len(tk)):
            cmd = JointCommand(
                tk.q_ref[i].tolist(),
                tk.dq_ref[i].tolist(),
                tk.kp[i].tolist(),
                tk.kd[i].tolist(),
                tk.tau_ff[i].tolist(),
                [int(p) for p in tk.phase[i]],
            )
            t = float(tk.t[i])
            log.tick(t, state, cmd, tuple(tk.u[i]), tuple(tk.track_ref[i]))
            state = be.step(cmd)
        log.event(float(tk.t[-1]), "info", "replayed every recorded command", "end")
    finally:
        be.close()
        log.close("replay done")
    return dst
