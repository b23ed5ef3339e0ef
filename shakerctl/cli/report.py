"""`shakerctl report` (being built; see the issue tracker)."""

from __future__ import annotations

import typer


def report() -> None:
    """Not built yet."""
    typer.echo("shakerctl report: not built yet", err=True)
    raise typer.Exit(code=1)
