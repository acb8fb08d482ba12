"""`trot validate MISSION...`: load and check missions without running them."""

from __future__ import annotations

from pathlib import Path

import click

from trotcli.cli.common import EXIT_BAD_INPUT
from trotcli.mission import load_mission
from trotcli.mission.feasibility import peak_commands
from trotcli.yamlfile import InputError


@click.command("validate")
@click.argument("missions", nargs=-1, required=True, type=click.Path(path_type=Path))
def validate_cmd(missions: tuple[Path, ...]) -> None:
    """Check MISSIONS (YAML files): fields, limits and, for paths, feasibility.

    Prints one line per mission, and a warning line for what loading changed (a velocity
    step ramped to the robot's acceleration limit); exit code 2 if any is bad.
    """
    bad = 0
    for path in missions:
        try:
            m = load_mission(path)
        except InputError as exc:
            click.echo(f"trot: error: {exc}", err=True)
            bad += 1
            continue
        line = f"ok  {path}: {m.kind}, {m.duration:.1f} s"
        if m.reference is not None:
            peaks = peak_commands(m)
            lim = m.robot.limits
            line += (
                f"; peak |vx| {peaks[0]:.2f}/{lim.vx:g} m/s, |vy| {peaks[1]:.2f}/{lim.vy:g}"
                f" m/s, |omega| {peaks[2]:.2f}/{lim.omega:g} rad/s"
            )
        click.echo(line)
        for text in m.warnings:
            click.echo(f"trot: warning: {text}", err=True)
    if bad:
        raise SystemExit(EXIT_BAD_INPUT)
