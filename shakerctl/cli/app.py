"""``shakerctl``: the root command.  Each sub-command lives in its own module.

The command modules import only typer, rich and the standard library at the top; each command
imports the numerical libraries (python-control, numpy, matplotlib, cvxpy) when it runs, so
that ``shakerctl --help`` and ``shakerctl --version`` answer at once.
"""

from __future__ import annotations

from typing import Annotated

import typer

from shakerctl import __version__
from shakerctl.cli import calibrate, compare, control, diagnose, report, schedule, sweep

app = typer.Typer(
    name="shakerctl",
    help="Design tool for variable-stroke tree shakers (Kramer 1967). Units: in, lb, s, cpm.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"shakerctl {__version__}")
        raise typer.Exit()


@app.callback()
def root(
    version: Annotated[bool, typer.Option(
        "--version", help="Print the version and exit.", is_eager=True,
        callback=_print_version)] = False,
) -> None:
    """Design tool for variable-stroke tree shakers (Kramer 1967). Units: in, lb, s, cpm."""


app.command("sweep")(sweep.sweep)
app.command("compare")(compare.compare)
app.command("diagnose")(diagnose.diagnose)
app.command("schedule")(schedule.schedule)
app.command("report")(report.report)
app.command("calibrate")(calibrate.calibrate)
app.command("control")(control.control)


def main() -> None:
    app()
