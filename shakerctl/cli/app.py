"""``shakerctl``: the root command.  Each sub-command lives in its own module."""

from __future__ import annotations

import typer

from shakerctl.cli import compare, diagnose, report, schedule, sweep

app = typer.Typer(
    name="shakerctl",
    help="Design tool for variable-stroke tree shakers (Kramer 1967). Units: in, lb, s, cpm.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

app.command("sweep")(sweep.sweep)
app.command("compare")(compare.compare)
app.command("diagnose")(diagnose.diagnose)
app.command("schedule")(schedule.schedule)
app.command("report")(report.report)


def main() -> None:
    app()
