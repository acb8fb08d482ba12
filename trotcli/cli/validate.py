"""`trot validate MISSION...`: load and check missions without running them."""

from __future__ import annotations

from pathlib import Path

import click

from trotcli.cli.common import EXIT_BAD_INPUT
from trotcli.mission import load_mission
from trotcli.mission.feasibility import demands
from trotcli.yamlfile import InputError

UNITS = ("m/s", "m/s", "rad/s", "m/s^2")  # of demands(): vx, vy, omega, acceleration


@click.command("validate")
@click.argument("missions", nargs=-1, required=True, type=click.Path(path_type=Path))
def validate_cmd(missions: tuple[Path, ...]) -> None:
    """Check MISSIONS (YAML files): fields, limits and, for paths, feasibility.

    Prints one line per mission (for a path: the peak of each limited quantity against its
    limit, and the least margin to one), how much corner rounding cuts each waypoint, and a
    warning line for what loading changed or doubts (a velocity step ramped to the robot's
    acceleration limit; a path too close to a limit for the published accuracy); exit code
    2 if any is bad.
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
            d = demands(m)
            peaks = ", ".join(
                f"|{k}| {d[k][0]:.2f}/{d[k][1]:g} {u}" for k, u in zip(d, UNITS, strict=True)
            )
            room = {k: 1.0 - peak / lim for k, (peak, lim) in d.items()}
            least = min(room, key=room.get)
            line += f"; peak {peaks}; margin {room[least]:.0%} ({least})"
        click.echo(line)
        for text in m.notes:
            click.echo(f"    {text}")
        for text in m.warnings:
            click.echo(f"trot: warning: {text}", err=True)
    if bad:
        raise SystemExit(EXIT_BAD_INPUT)
