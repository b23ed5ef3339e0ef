"""`shakerctl diagnose` (being built; see the issue tracker)."""

from __future__ import annotations

import typer


def diagnose() -> None:
    """Not built yet."""
    typer.echo("shakerctl diagnose: not built yet", err=True)
    raise typer.Exit(code=1)
