"""What every verb shares: one-line errors with exit code 2, progress display."""

from __future__ import annotations

import sys

import click

from trotcli.yamlfile import InputError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class TrotGroup(click.Group):
    """Turns the errors a user can cause into one line on stderr and exit code 2."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except InputError as exc:
            click.echo(f"trot: error: {exc}", err=True)
            ctx.exit(EXIT_BAD_INPUT)


class Progress:
    """A one-line progress bar in mission time on stderr (only when it is a terminal)."""

    def __init__(self, label: str, enabled: bool | None = None, width: int = 30):
        self.label = label
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.width = width

    def __call__(self, t: float, total: float) -> None:
        if not self.enabled:
            return
        frac = min(1.0, t / total) if total > 0 else 1.0
        n = int(frac * self.width)
        bar = "#" * n + "-" * (self.width - n)
        sys.stderr.write(f"\r{self.label} [{bar}] {t:6.1f}/{total:.1f} s")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()
