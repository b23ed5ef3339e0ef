"""`shakerctl diagnose DATA.csv [--scenario FILE] [--json]`: name what the model gets wrong."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from shakerctl.cli.common import JsonOpt, ScenarioOpt, echo_json, handle_input_errors
from shakerctl.errors import InputError

DataArg = Annotated[
    Path | None,
    typer.Argument(help="Measured CSV (machine,freq_cpm,spring_lb_in,added_weight_lb,valve_deg,"
                   "stroke_pp_in,accel_0p_in_s2); default: the scenario's measured file.",
                   show_default=False),
]


@handle_input_errors
def diagnose(data: DataArg = None, scenario: ScenarioOpt = None, json: JsonOpt = False) -> None:
    """Find what the baseline gets wrong in measured data, name the cause, measure the gain."""
    from shakerctl.cli.progress import steps

    with steps("Loading the model libraries") as step:
        from shakerctl.analysis.diagnose import diagnose as run
        from shakerctl.io import dumps
        from shakerctl.model.scenario import load_scenario

        step("Reading the scenario")
        sc = load_scenario(scenario)
        if data is None:
            data = sc.data.get("measured")
            if data is None:
                raise InputError("no DATA file given and the scenario names no [data] "
                                 "measured file", path=str(sc.source))
        step(f"Diagnosing {data.name} (fitting every candidate cause; 15-30 s)")
        result = run(data, sc)
    if json:
        echo_json(dumps(result.summary()))
        return
    console = Console(highlight=False)
    for name, md in result.machines.items():
        t = Table(title=f"{name} machine: best effect = {md.best_effect}", title_justify="left")
        for col in ("model", "score", "stroke rms (in)", "accel ln-rms", "cv stroke rms (in)",
                    "parameters"):
            t.add_column(col, justify="left" if col in ("model", "parameters") else "right")
        rows = [md.baseline, *md.candidates]
        for c in rows:
            par = ", ".join(f"{k}={v:.4g}" for k, v in c.params.items())
            arms = "-" if c.accel_log_rms is None else f"{c.accel_log_rms:.3f}"
            style = "bold green" if c.effect == md.best_effect else None
            t.add_row(c.effect, f"{c.score:.1f}", f"{c.stroke_rms_in:.3f}", arms,
                      f"{c.cv_stroke_rms_in:.3f}", par, style=style)
        console.print(t)
    console.print()
    console.print(result.report(), markup=False, soft_wrap=True)
