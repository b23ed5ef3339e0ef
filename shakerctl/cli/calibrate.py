"""`shakerctl calibrate DATA.csv [--scenario FILE] [--machine NAME] [--fit-closed] [--json]
[--out FILE.toml] [--plot FILE.svg]`: fit the valve law to a user's measurements."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from shakerctl.cli.common import JsonOpt, ScenarioOpt, echo_json, handle_input_errors, path_value

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from shakerctl.analyses.calibrate import ValveFit

DataArg = Annotated[
    Path,
    typer.Argument(parser=path_value, metavar="DATA",
                   help="Valve measurements, CSV with the columns valve_deg, damping_lb_s_in "
                        "(damping measured) or valve_deg, freq_cpm, spring_lb_in, "
                        "added_weight_lb, stroke_pp_in (strokes, inverted through the "
                        "machine's model)."),
]


@handle_input_errors
def calibrate(
    data: DataArg,
    scenario: ScenarioOpt = None,
    machine: Annotated[str | None, typer.Option(
        "--machine", help="The machine whose valve is fitted (default: variable, else the "
                          "only machine with a valve).")] = None,
    fit_closed: Annotated[bool, typer.Option(
        "--fit-closed", help="Fit the closing angle closed_deg too (default: the "
                             "scenario's).")] = False,
    out: Annotated[Path | None, typer.Option(
        "--out", parser=path_value, metavar="FILE.toml",
        help="Write the fitted law as the machine's valve table (\\[variable.valve] or "
             "\\[machines.NAME.valve]).")] = None,
    plot: Annotated[Path | None, typer.Option(
        "--plot", parser=path_value, metavar="FILE.svg",
        help="Write damping against angle: the measured points and the fitted law.")] = None,
    json: JsonOpt = False,
) -> None:
    """Fit the valve law C = c_floor + c_orifice / (a + leak)^2 to measured damping or strokes."""
    from shakerctl.analyses.calibrate import calibrate_valve, load_measurements, valved_machine
    from shakerctl.io import check_out_file, dumps, write_atomic
    from shakerctl.model.scenario import load_scenario

    for target, what in ((out, "--out"), (plot, "--plot")):
        if target is not None:
            check_out_file(target, what)
    sc = load_scenario(scenario)
    vm = valved_machine(sc, machine)
    meas = load_measurements(data, max_deg=vm.valve.max_deg)
    result = calibrate_valve(meas, vm, fit_closed=fit_closed)
    if out is not None:
        write_atomic(out, result.toml_fragment())
    if plot is not None:
        write_atomic(plot, figure_svg(result))
    if json:
        echo_json(dumps(result.summary()))
        return
    console = Console(highlight=False)
    console.print(_params_table(result), crop=False)
    for line in _correlation_lines(result):
        console.print(line, markup=False, crop=False)
    console.print()
    console.print("Points: C and C law in lb-s/in, ln res = ln(C / C law)"
                  + ("; cpm, K lb/in, W lb, strokes in" if meas.mode == "stroke" else ""),
                  markup=False)
    console.print(_points_table(result), crop=False)
    for p in result.points:
        if p["message"]:
            console.print(f"line {p['line']}: {p['message']}", markup=False)
    for target, what in ((out, "valve table"), (plot, "plot")):
        if target is not None:
            console.print(f"wrote {what}: {target}", markup=False, soft_wrap=True)


def _g(v: float | None, spec: str = ".4g") -> str:
    return "-" if v is None else format(v, spec)


def _params_table(r: ValveFit) -> Table:
    """The fitted parameters, lmfit-style: value, standard error, bounds, a flag at a bound."""
    from rich import box

    s = r.summary()
    n = s["valve"]["area_exponent"]
    t = Table(title=f"Valve law of {s['machine']}, fitted to {s['data']} ({s['mode']} mode)\n"
                    f"C = c_floor + c_orifice / (a + leak_area_frac)^{n:g}: {s['n_used']} of "
                    f"{s['n_rows']} points, rms ln-residual {s['rms_log_residual']:.4f}",
              title_justify="left", box=box.SIMPLE_HEAD, padding=(0, 1), show_edge=False)
    for col, just in (("parameter", "left"), ("value", "right"), ("std err", "right"),
                      ("rel", "right"), ("bounds", "left"), ("", "left")):
        t.add_column(col, justify=just, overflow="fold")  # type: ignore[arg-type]
    for p in s["params"]:
        rel = (f"{100 * p['stderr'] / abs(p['value']):.0f} %"
               if p["stderr"] is not None and p["value"] else "-")
        t.add_row(p["name"], _g(p["value"], ".6g"), _g(p["stderr"], ".3g"), rel,
                  f"[{p['min']:g}, {p['max']:g}]", "AT BOUND" if p["at_bound"] else "",
                  style="bold red" if p["at_bound"] else None)
    for name, v in s["fixed"].items():
        t.add_row(name, _g(v, ".6g"), "fixed", "", "", "")
    return t


def _correlation_lines(r: ValveFit) -> list[str]:
    corr = sorted(r.fit.correlation.items(), key=lambda kv: -abs(kv[1]))
    shown = [(k, v) for k, v in corr if abs(v) >= 0.1]
    if not shown:
        return ["correlations: all below 0.1" if corr else "correlations: none (no standard "
                "errors)"]
    lines = ["correlations (those below 0.1 not shown):"]
    lines += [f"  C({k.replace('|', ', ')}) = {v:+.3f}" for k, v in shown]
    return lines


def _points_table(r: ValveFit) -> Table:
    """One row per measurement: the damping (measured or inverted), the law's, the residual."""
    from rich import box

    stroke = r.measurements.mode == "stroke"
    t = Table(box=box.SIMPLE_HEAD, padding=(0, 1), show_edge=False)
    cols: list[tuple[str, Any]] = [("line", "right"), ("deg", "right")]
    if stroke:
        cols += [("cpm", "right"), ("K", "right"), ("W", "right"), ("stroke", "right")]
    cols += [("C", "right"), ("C law", "right"), ("ln res", "right")]
    if stroke:
        cols += [("stroke law", "right")]
    for name, just in cols:
        t.add_column(name, justify=just, overflow="fold")
    for p in r.points:
        row = [str(p["line"]), f"{p['valve_deg']:g}"]
        if stroke:
            row += [f"{p['freq_cpm']:g}", f"{p['spring_lb_in']:g}", f"{p['added_weight_lb']:g}",
                    f"{p['stroke_pp_in']:.4g}"]
        used = p["status"] == "used"
        row += [_g(p["damping_lb_s_in"]) if used else p["status"].replace("_", " "),
                _g(p["damping_model_lb_s_in"]), _g(p["log_residual"], "+.3f")]
        if stroke:
            row += [_g(p["stroke_model_pp_in"])]
        t.add_row(*row, style=None if used else "dim")
    return t


def figure(result: ValveFit) -> Figure:
    """Damping against valve angle: the measured points (used and left out) and the fitted
    law, on a log axis.  Selects matplotlib's Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import numpy as np
    from matplotlib.figure import Figure

    from shakerctl.analyses.calibrate import USED
    from shakerctl.model.valve import damping_lb_s_in

    v = result.valve
    fig = Figure(figsize=(7.0, 4.5), layout="constrained")
    ax = fig.subplots()
    grid = np.linspace(0.0, v.max_deg, 361)
    ax.plot(grid, damping_lb_s_in(grid, v), lw=1.6, color="C0", label="fitted law")
    ax.plot(grid, damping_lb_s_in(grid, result.start), lw=1.0, ls="--", color="0.5",
            label="the scenario's law")
    used = [p for p in result.points if p["status"] == USED]
    ax.plot([p["valve_deg"] for p in used], [p["damping_lb_s_in"] for p in used], "o",
            color="C1", ms=4, label=f"measured ({len(used)} used)")
    left = [p for p in result.points if p["status"] != USED]
    if left:  # no coefficient to plot: the angle alone, marked at the top of the axes
        ax.plot([p["valve_deg"] for p in left], [0.97] * len(left), "v", color="C3",
                transform=ax.get_xaxis_transform(), clip_on=False,
                label=f"left out ({len(left)}): angle only")
    ax.set_yscale("log")
    ax.set(xlabel="valve angle (deg, 0 = open)", ylabel="damping coefficient C (lb-s/in)",
           title=f"Valve law of {result.machine.name}: rms ln-residual "
                 f"{result.fit.rms_log:.3f}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def figure_svg(result: ValveFit) -> bytes:
    """:func:`figure` as SVG bytes."""
    import io

    buf = io.BytesIO()
    figure(result).savefig(buf, format="svg")
    return buf.getvalue()
