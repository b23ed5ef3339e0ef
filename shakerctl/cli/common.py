"""Pieces every command shares: the scenario option and the bad-input handler."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console

from shakerctl.errors import InputError

F = TypeVar("F", bound=Callable[..., Any])

err_console = Console(stderr=True, highlight=False, emoji=False)

ScenarioOpt = Annotated[
    Path | None,
    typer.Option("--scenario", help="Scenario TOML file (default: the embedded kramer1967.toml)."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON document on stdout.")]


def handle_input_errors(func: F) -> F:
    """Turn :class:`InputError` into one message on stderr and exit status 2 (no traceback)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except InputError as exc:
            err_console.print(f"shakerctl: error: {exc}", markup=False, soft_wrap=True)
            raise typer.Exit(code=2) from None

    return wrapper  # type: ignore[return-value]


def echo_json(text: str) -> None:
    sys.stdout.write(text + "\n")
