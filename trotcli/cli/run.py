"""`trot run MISSION`: run a mission on the simulator (or the robot), log it, summarise it."""

from __future__ import annotations

import signal
from pathlib import Path

import click

from trotcli.analysis.summary import format_run_summary
from trotcli.cli.common import Progress
from trotcli.log.runlog import log_path, open_run_log
from trotcli.mission import load_mission
from trotcli.runner import StopFlag, mission_t_zero, run


@click.command("run")
@click.argument("mission", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--backend",
    type=click.Choice(["sim"]),
    default="sim",
    show_default=True,
    help="Where to run: sim = PyBullet (embedded).",
)
@click.option("--gui", is_flag=True, help="Open the PyBullet window to watch (implies --realtime).")
@click.option("--realtime", is_flag=True, help="Pace the simulation to the wall clock.")
@click.option(
    "--seed",
    type=int,
    default=0,
    show_default=True,
    help="Seed for the simulator's initial-pose jitter.",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("logs"),
    show_default=True,
    help="Folder for the run's log.",
)
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
def run_cmd(
    mission: Path, backend: str, gui: bool, realtime: bool, seed: int, out: Path, quiet: bool
) -> None:
    """Run MISSION (a YAML file), log it to OUT, print a summary.

    Exit code 0 when the mission completes, 1 when it fails (the robot fell or the run was
    stopped), 2 for bad input.
    """
    m = load_mission(mission)
    from trotcli.backends.pybullet_sim import PyBulletBackend

    path = log_path(out, m.name)
    click.echo(f"log: {path}", err=True)
    be = PyBulletBackend(m.robot, gui=gui, realtime=realtime, seed=seed)
    log = open_run_log(path, m, t_zero=mission_t_zero(m), backend=backend, seed=seed)
    result = run_logged(m, be, log, quiet=quiet)
    click.echo(format_run_summary(m, result, backend))
    click.echo(f"log: {path}")
    if result.status != "done":
        click.echo(f"trot: mission failed: {result.reason}", err=True)
    raise SystemExit(result.exit_code)


def run_logged(m, be, log, *, quiet: bool = True, label: str | None = None):
    """Run with Ctrl-C / SIGTERM ending the mission cleanly; the log is always finished."""
    stop = StopFlag()
    previous = {
        s: signal.signal(s, lambda n, f: stop.set(signal.Signals(n).name))
        for s in (signal.SIGINT, signal.SIGTERM)
    }
    progress = Progress(label or m.name, enabled=None if not quiet else False)
    result = None
    try:
        result = run(m, be, progress=progress, stop=stop, log=log)
    finally:
        progress.close()
        be.close()
        for s, h in previous.items():
            signal.signal(s, h)
        reason = result.reason or result.status if result is not None else "crashed"
        log.close(reason)
    return result
