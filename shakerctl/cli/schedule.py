"""`shakerctl schedule` (being built; see the issue tracker)."""

from __future__ import annotations

import typer


def schedule() -> None:
    """Not built yet."""
    typer.echo("shakerctl schedule: not built yet", err=True)
    raise typer.Exit(code=1)
