"""`shakerctl diagnose DATA.csv [--scenario FILE] [--json] [--save FILE.toml] [--cluster ADDRESS]`:
name what the model gets wrong; ``--save`` writes the scenario with the fitted models
(``[fitted.MACHINE]``); ``--cluster`` evaluates the nonlinear tables on a dask cluster."""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table

from shakerctl.cli.common import (
    JsonOpt,
    ScenarioOpt,
    echo_json,
    handle_input_errors,
    path_value,
    wrap_text,
)
from shakerctl.errors import InputError

if TYPE_CHECKING:
    from shakerctl.analyses.diagnose.result import Diagnosis, MachineDiagnosis
    from shakerctl.analyses.measured import MeasuredData
    from shakerctl.model.scenario import Scenario
    from shakerctl.solvers.executor import DaskCluster

DataArg = Annotated[
    Path | None,
    typer.Argument(help="Measured CSV with the columns machine, freq_cpm, spring_lb_in, "
                   "added_weight_lb, valve_deg, stroke_pp_in, accel_0p_in_s2 (default: the "
                   "scenario's measured file).",
                   show_default=False),
]
#: rows above which the progress display names each machine as it is diagnosed
LARGE_ROWS = 200


def _candidates(md: MeasuredData) -> dict[str, list[str] | None]:
    """The candidates each machine's data can fit (None: all); refuse data too small to
    diagnose.

    A machine needs readings at two or more frequencies and at least one reading more than the
    smallest candidate has parameters (its global parameters plus one damping per valve angle
    where it fits one); a candidate with more parameters than the machine has readings is left
    out, with a warning.
    """
    import numpy as np

    from shakerctl.analyses.diagnose.candidates import catalogue
    from shakerctl.errors import warn_input

    plan: dict[str, list[str] | None] = {}
    for name, d in md.machines.items():
        first, last = int(d.line.min()), int(d.line.max())
        lines = f"line {first}" if first == last else f"lines {first}-{last}"
        n_points = int(d.has_stroke.sum() + d.has_accel.sum())
        n_freq = len(np.unique(d.freq_cpm[d.has_stroke | d.has_accel]))
        if n_freq < 2:
            raise InputError(f"the {name} machine has readings at {n_freq} frequency "
                             f"({lines}); a diagnosis needs two or more", path=md.path)
        angles = d.valve_deg[np.isfinite(d.valve_deg)]  # none where the machine has no valve
        n_angles = len(np.unique(angles))
        sizes = {c.name: c.n_global + (n_angles if c.local is not None else 0)
                 for c in catalogue(name, n_angles > 0)[1:]}
        smallest = min(sizes.values())
        if n_points < smallest + 1:
            raise InputError(f"the {name} machine has {n_points} readings ({lines}); the "
                             f"smallest candidate has {smallest} parameters, so a diagnosis "
                             f"needs at least {smallest + 1}", path=md.path)
        left_out = [c for c, k in sizes.items() if k > n_points]
        if left_out:
            warn_input(f"{name} machine: {', '.join(left_out)} left out (more parameters than "
                       f"the {n_points} readings)", path=md.path)
        plan[name] = [c for c in sizes if c not in left_out] if left_out else None
    return plan


@handle_input_errors
def diagnose(
    data: DataArg = None,
    scenario: ScenarioOpt = None,
    json: JsonOpt = False,
    max_rows: Annotated[int | None, typer.Option(
        "--max-rows", min=1, help="Largest data file diagnosed, in rows (default: the limit in "
                                  "docs/scenario-format.md).")] = None,
    save: Annotated[Path | None, typer.Option(
        "--save", parser=path_value, metavar="FILE.toml",
        help="Write the scenario with the fitted models (\\[fitted.MACHINE] tables), for "
             "--scenario of every command.")] = None,
    cluster: Annotated[str | None, typer.Option(
        "--cluster", metavar="ADDRESS",
        help="Evaluate the nonlinear tables on the workers of a running dask.distributed "
             "scheduler, e.g. tcp://host:8786 (needs shakerctl\\[cluster]; same result).")] = None,
) -> None:
    """Find what the baseline gets wrong in measured data, name the cause, measure the gain."""
    from shakerctl.cli.progress import steps

    if save is not None:
        from shakerctl.io import check_out_file

        check_out_file(save, "--save")
    with steps("Loading the model libraries") as step:
        from shakerctl.analyses.diagnose import diagnose as run
        from shakerctl.analyses.diagnose import render
        from shakerctl.io import dumps
        from shakerctl.model.scenario import load_scenario

        step("Reading the scenario")
        sc = load_scenario(scenario)
        if data is None:
            data = sc.data.get("measured")
            if data is None:
                raise InputError("no DATA file given and the scenario names no [data] "
                                 "measured file", path=str(sc.source))
        from shakerctl.analyses.measured import (
            MAX_DATA_ROWS,
            MeasuredData,
            load_measured,
            machine_valves,
        )

        measured = load_measured(data, max_rows=max_rows if max_rows is not None else MAX_DATA_ROWS,
                                 machines=machine_valves(sc))
        plan = _candidates(measured)
        executor = None
        if cluster is not None:
            step(f"Connecting to the dask scheduler at {cluster}")
            executor = _connect(cluster)
        n_rows = sum(len(d) for d in measured.machines.values())
        if n_rows <= LARGE_ROWS and all(p is None for p in plan.values()):
            step(f"Diagnosing {data.name} (fitting every candidate cause; 15-30 s)")
            result = run(measured, sc, executor=executor)
        else:  # one machine at a time: its own candidates, and progress per machine
            from shakerctl.analyses.diagnose.result import Diagnosis

            parts: dict[str, MachineDiagnosis] = {}
            for i, (name, d) in enumerate(measured.machines.items(), start=1):
                step(f"Diagnosing {data.name}: the {name} machine, {len(d)} rows "
                     f"({i} of {len(measured.machines)})")
                one = MeasuredData(measured.path, {name: d})
                parts[name] = run(one, sc, effects=plan[name], executor=executor).machines[name]
            result = Diagnosis(measured.path, str(sc.source), parts)
        if save is not None:
            step(f"Writing {save}")
            _save(result, sc, Path(data), save)
    if json:
        echo_json(dumps(result.summary()))
        return
    console = Console(highlight=False)
    for md in result.machines.values():
        console.print(_machine_table(md, console.width), crop=False)
    console.print()
    console.print(wrap_text(render(result), console.width), markup=False, crop=False,
                  overflow="ignore", soft_wrap=True)


def _connect(address: str) -> DaskCluster:
    """The client of the dask scheduler at ``address``, closed when the command ends."""
    import click

    from shakerctl.solvers.executor import DaskCluster

    try:
        ex = DaskCluster(address)
    except InputError as exc:
        raise InputError(f"--cluster: {exc.message}") from None
    ctx = click.get_current_context(silent=True)
    if ctx is not None:
        ctx.call_on_close(ex.close)
    return ex


def _save(result: Diagnosis, sc: Scenario, data: Path, out: Path) -> None:
    """Write the scenario ``sc`` with the fitted models of ``result`` to ``out``, atomically
    (its text kept; the data file named relative to ``out`` with its SHA-256)."""
    import hashlib

    from shakerctl.io import write_atomic
    from shakerctl.model.fitted_toml import FittedSource, relative_to, saved_text

    try:
        digest = hashlib.sha256(data.read_bytes()).hexdigest()
    except OSError as exc:
        raise InputError(f"cannot read the data file: {exc.strerror or exc}",
                         path=str(data)) from None
    source = FittedSource(relative_to(data, out.resolve().parent), digest)
    models = {name: md.fitted_model(source) for name, md in result.machines.items()}
    write_atomic(out, saved_text(sc.text, sc.source, out, models))


def _machine_table(md: MachineDiagnosis, width: int) -> Table:
    """One machine's candidates as a table of at most ``width`` columns where it can be.

    The parameters stand one per line, ``name = value``: in a column of their own where the
    whole table fits ``width``, else under their candidate's row (indented, in the model
    column), so that no name or number is broken across lines.
    """
    wide = _candidates_table(md, params_below=False)
    probe = Console(width=10_000, file=io.StringIO(), highlight=False)
    if probe.measure(wide).maximum <= width:
        return wide
    return _candidates_table(md, params_below=True)


def _candidates_table(md: MachineDiagnosis, params_below: bool) -> Table:
    from rich import box

    rows = [md.baseline, *md.candidates]
    t = Table(title=f"{md.machine} machine: best effect = {md.best_effect}",
              title_justify="left", box=box.SIMPLE_HEAD, padding=(0, 1, 0, 0),
              show_edge=False)
    t.add_column("model", no_wrap=True)
    for col in ("score", "stroke\nrms (in)", "accel\nln-rms", "cv stroke\nrms (in)"):
        t.add_column(col, justify="right", no_wrap=True)
    if not params_below:
        t.add_column("parameters", no_wrap=True)
    for c in rows:
        pars = [f"{k} = {v:.4g}" for k, v in c.params.items()]
        arms = "-" if c.accel_log_rms is None else f"{c.accel_log_rms:.3f}"
        style = "bold green" if c.effect == md.best_effect else None
        cells = [c.effect, f"{c.score:.1f}", f"{c.stroke_rms_in:.3f}", arms,
                 f"{c.cv_stroke_rms_in:.3f}"]
        if params_below:
            t.add_row(*cells, style=style)
            for line in pars:
                t.add_row(f"  {line}", "", "", "", "", style=style)
        else:
            t.add_row(*cells, "\n".join(pars), style=style)
    return t
