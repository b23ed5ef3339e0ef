"""`shakerctl compare` (being built; see the issue tracker)."""

from __future__ import annotations

import typer


def compare() -> None:
    """Not built yet."""
    typer.echo("shakerctl compare: not built yet", err=True)
    raise typer.Exit(code=1)
