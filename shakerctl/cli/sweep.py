"""`shakerctl sweep` (being built; see the issue tracker)."""

from __future__ import annotations

import typer


def sweep() -> None:
    """Not built yet."""
    typer.echo("shakerctl sweep: not built yet", err=True)
    raise typer.Exit(code=1)
