"""`trot recover LOG`: rewrite a log cut short by a crash into one the Rerun viewer opens."""

from __future__ import annotations

from pathlib import Path

import click

from trotcli.cli.common import EXIT_BAD_INPUT
from trotcli.log import LogError, recover


@click.command("recover")
@click.argument("log", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--out",
    "-o",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Where to write [default: LOG with -recovered before .mcap].",
)
def recover_cmd(log: Path, out: Path | None) -> None:
    """Rewrite the readable records of LOG (e.g. after SIGKILL or power loss) into a
    complete MCAP file with its summary and footer."""
    out = out or log.with_name(log.stem + "-recovered.mcap")
    try:
        r = recover(log, out)
    except LogError as exc:
        click.echo(f"trot: error: {exc}", err=True)
        raise SystemExit(EXIT_BAD_INPUT) from None
    how = f"the source was cut short ({r.problem})" if r.truncated else "the source was complete"
    click.echo(
        f"recovered: {out}: {r.messages} messages, {r.attachments} attachments, "
        f"{r.metadata} metadata records; {how}"
    )
