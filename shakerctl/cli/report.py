"""`shakerctl report`: one self-contained HTML report of the whole study."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from shakerctl.cli.common import (
    JsonOpt,
    ScenarioOpt,
    echo_json,
    err_console,
    handle_input_errors,
    path_value,
)
from shakerctl.errors import InputError


@handle_input_errors
def report(
    scenario: ScenarioOpt = None,
    data: Annotated[Path | None, typer.Option(
        "--data", parser=path_value, metavar="FILE",
        help="Measured CSV (default: the scenario's data.measured file).")] = None,
    out: Annotated[Path | None, typer.Option(
        "--out", parser=path_value, metavar="FILE",
        help="HTML file to write (default: reports/<scenario>.html, "
             "reports/kramer1967.html for the embedded default).")] = None,
    section: Annotated[list[str] | None, typer.Option(
        "--section", help="Build only these sections (repeatable): models, sweeps, thesis, "
                          "measured, diagnosis, schedule, control, runup.")] = None,
    strict: Annotated[bool, typer.Option(
        "--strict", help="Stop with the analysis's error (exit 1) when one fails, instead of "
                         "reporting its section as failed.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress bar.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Write one self-contained HTML report of the whole study, with a summary for designers.

    Sections: models, sweeps, thesis, measured, diagnosis, schedule, control and runup.
    """
    import matplotlib

    matplotlib.use("Agg")  # figures to files only
    from shakerctl.model.scenario import load_scenario
    from shakerctl.report import SECTION_IDS, build_report

    for sid in section or ():
        if sid not in SECTION_IDS:
            raise InputError(f"--section: unknown section {sid!r} (known: "
                             + ", ".join(SECTION_IDS) + ")")
    scn = load_scenario(scenario)
    if data is not None:  # a bad data file is refused before the report is built
        from shakerctl.analyses.measured import load_measured, machine_valves

        load_measured(data, machines=machine_valves(scn))
    from shakerctl.io import check_out_file

    target = out if out is not None else Path("reports") / f"{scn.source.stem}.html"
    check_out_file(target)  # an unwritable target is refused before the report is built
    with Progress(TextColumn("[bold]{task.description:<22}"), BarColumn(),
                  TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                  console=err_console, transient=False, disable=quiet) as bar:
        task = bar.add_task("Report", total=1)

        def progress(label: str, done: int, total: int) -> None:
            bar.update(task, description=label, completed=done, total=total)

        result = build_report(scn, data, target, progress, sections=section or None,
                              strict=strict)
    for w in result.warnings:
        err_console.print(f"shakerctl: warning: {w}", markup=False)
    if json_out:
        from shakerctl.io import dumps

        echo_json(dumps(result.summary()))
    err_console.print(f"wrote {result.path} ({result.size_bytes / 1e6:.2f} MB, "
                      f"{result.build_s:.1f} s)", markup=False)
