"""Report sections wired to the analyses' result objects.

Each builder runs one analysis through the entry point its CLI command uses, keeps the result
object in the build context, and renders only its ``summary()`` (tables) and ``plot()`` (or
figures drawn from the summary's numbers).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from shakerctl.analyses.defaults import DEFAULT_DAMPING
from shakerctl.analyses.sweep import run_sweep
from shakerctl.analyses.thesis.compare import ThesisComparison, compare_thesis
from shakerctl.report import figures
from shakerctl.report.sections import (
    Fig,
    Para,
    Section,
    Table,
    figure,
    fmt,
    kv_table,
    summary_blocks,
    table,
)

if TYPE_CHECKING:
    from shakerctl.report.context import Context


def records_table(records: list[dict[str, Any]], caption: str, key: str,
                   cols: tuple[str, ...], note: str = "") -> Table:
    return table(caption, cols, [[r.get(c) for c in cols] for r in records], note, key)


SWEEP_COLS = ("freq_cpm", "spring_lb_in", "added_weight_lb", "valve_deg", "damping_lb_s_in",
              "stroke_pp_in", "accel_0p_in_s2", "phase_deg")
BODE_FREQ = "100:800:351"


def _valve_map_figure(res: Any, closed_deg: float) -> Any:
    """Stroke vs valve angle, one curve per frequency, one panel per added weight."""
    n_w = res.shape[1]
    fig, axes = figures.new_figure(ncols=n_w, width=4.2 * n_w, height=3.4)
    for j in range(n_w):
        ax = axes[0][j]
        for n, f in enumerate(res.freq_cpm):
            ax.plot(res.valve_deg, res.stroke_pp_in[0, j, :, n], label=f"{f:g} cpm")
        ax.axvline(closed_deg, color="0.5", ls=":", lw=1)
        ax.set_xlabel("valve angle (deg)")
        ax.set_ylabel("stroke, peak-to-peak (in)")
        ax.set_title(f"K = {res.spring_lb_in[0]:g} lb/in, W = {res.added_weight_lb[j]:g} lb",
                     fontsize=9)
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=7, frameon=False,
               title="crank speed", title_fontsize=7)
    return fig


def _valve_map(ctx: Context, name: str, machine: Any, grid: Any) -> Fig:
    """Stroke against the valve's whole travel at the grid's crank speeds and added weights
    (first spring); the sweep is kept for the summary's stroke range."""
    valve = machine.valve
    res = run_sweep(machine, grid.freq_cpm, grid.spring_lb_in[:1], grid.added_weight_lb,
                    valve_deg=np.linspace(0.0, valve.max_deg, 181))
    ctx.results.setdefault("sweep.valve_map", {})[name] = (res, valve.closed_deg)
    who = "" if name == "variable" else f"{name}: "
    return figure(_valve_map_figure(res, valve.closed_deg),
                  f"{who}Stroke against valve angle at the test frequencies: the range the "
                  "valve controls, from the open-valve stroke to the rigid-boom stroke at "
                  f"closure ({fmt(valve.closed_deg, 'valve_deg')} deg, dotted).")


def _has_valve_angle(row: dict[str, Any]) -> bool:
    """A measured row taken at a valve angle (the machine has a valve)."""
    v = row.get("valve_deg")
    return v is not None and bool(np.isfinite(v))


def _bode(res: Any, caption: str, weight_index: int = 0, title: str | None = None,
          closed_deg: float | None = None) -> Fig:
    """A Bode family of one sweep (coincident curves merged, a flat phase left out); with
    ``closed_deg``, the valve angles at or past it are marked closed where they coincide."""
    override = title
    curves = []
    closed: list[str] = []
    if res.damping_lb_s_in is None:  # no valve: one curve per configuration
        for i, k in enumerate(res.spring_lb_in):
            for j, w in enumerate(res.added_weight_lb):
                curves.append((f"K = {k:g} lb/in, W = {w:g} lb", res.stroke_pp_in[i, j, 0],
                               res.phase_deg[i, j, 0]))
        title, legend = "Bode family, constant-stroke machine", ""
    else:
        for m, c in enumerate(res.damping_lb_s_in):
            label = (f"{res.valve_deg[m]:g} deg (C = {c:.3g})" if res.valve_deg is not None
                     else f"{c:g}")
            curves.append((label, res.stroke_pp_in[0, weight_index, m],
                           res.phase_deg[0, weight_index, m]))
            if (closed_deg is not None and res.valve_deg is not None
                    and res.valve_deg[m] >= closed_deg):
                closed.append(label)
        legend = "valve angle (C, lb-s/in)" if res.valve_deg is not None else "C (lb-s/in)"
        title = (f"Bode family, variable-stroke machine, K = {res.spring_lb_in[0]:g} lb/in, "
                 f"W = {res.added_weight_lb[weight_index]:g} lb")
    fig, note = figures.bode_figure(res.freq_cpm, curves, title if override is None
                                    else override, legend, closed)
    return figure(fig, caption + (" " + note if note else ""))


def _cli_list(values: Any) -> str:
    """Settings as typed on the command line: ``325,408``."""
    return ",".join(f"{float(v):g}" for v in values)


def network_sweep_section(ctx: Context, note: Para | None = None) -> Section:
    """Bode families of the scenario's network machines (:func:`run_sweep`): one curve per
    valve angle of the machine's grid (first spring, every added weight: one figure each), or
    per spring x added weight without a valve."""
    from shakerctl.model.units import parse_freq

    sec = Section("sweeps", "Frequency sweeps")
    sec.sources.append("shakerctl.analyses.sweep.run_sweep -> SweepResult")
    if note is not None:
        sec.add(note)
    scn = ctx.scenario
    freq = parse_freq(BODE_FREQ)
    for name, m in scn.networks.items():
        g = scn.grid(name)
        sec.add(Para(f"{name}: {m.description or 'a machine given as a network'}; steady-state "
                     "response derived from its network."))
        if m.has_valve and g.valve_deg:
            res = run_sweep(m, freq, g.spring_lb_in[:1], g.added_weight_lb,
                            valve_deg=g.valve_deg)
            for j, w in enumerate(g.added_weight_lb):
                sec.add(_bode(res, f"Bode family against valve angle: {name}, K = "
                                   f"{fmt(g.spring_lb_in[0], 'spring_lb_in')} lb/in, W = "
                                   f"{fmt(w, 'added_weight_lb')} lb.", j,
                              f"Bode family, {name}, K = {g.spring_lb_in[0]:g} lb/in, "
                              f"W = {w:g} lb",
                              m.valve.closed_deg if m.valve is not None else None))
            if m.valve is not None and g.freq_cpm:
                sec.add(_valve_map(ctx, name, m, g))
        elif not m.has_valve:
            res = run_sweep(m, freq, g.spring_lb_in, g.added_weight_lb)
            sec.add(_bode(res, f"Bode family: {name}, every spring and added weight.",
                          title=f"Bode family, {name}"))
    return sec


def sweep_section(ctx: Context) -> Section:
    sec = Section("sweeps", "Frequency sweeps")
    sec.sources.append("shakerctl.analyses.sweep.run_sweep -> SweepResult")
    from shakerctl.model.units import parse_freq, parse_grid

    scn = ctx.scenario
    damp = parse_grid(DEFAULT_DAMPING, "--damping")
    freq = parse_freq(BODE_FREQ)
    vg, cg = scn.variable_grid, scn.constant_grid
    sec.add(Para("Closed-form steady-state response of the shared model over a grid of "
                 "frequency x damping (or valve angle) x added weight x spring; stroke "
                 "peak-to-peak, acceleration zero-to-peak, phase of the beam against the "
                 "crank.  One curve per damping coefficient or valve angle."))
    by_damping = run_sweep(scn.variable, freq, vg.spring_lb_in, vg.added_weight_lb,
                     damping_lb_s_in=damp)
    by_valve = run_sweep(scn.variable, freq, vg.spring_lb_in, vg.added_weight_lb,
                   valve_deg=vg.valve_deg)
    for j, w in enumerate(vg.added_weight_lb):
        sec.add(_bode(by_damping, f"Bode family against damping: variable machine, K = "
                                  f"{fmt(vg.spring_lb_in[0], 'spring_lb_in')} lb/in, added weight "
                                  f"{fmt(w, 'added_weight_lb')} lb "
                                  f"(shakerctl sweep --damping {DEFAULT_DAMPING}).", j))
    for j, w in enumerate(vg.added_weight_lb):
        sec.add(_bode(by_valve, f"Bode family against valve angle (through the valve law): "
                                f"variable machine, K = {fmt(vg.spring_lb_in[0], 'spring_lb_in')} "
                                f"lb/in, added weight {fmt(w, 'added_weight_lb')} lb.", j,
                      closed_deg=scn.variable.valve_law.closed_deg))
    sec.add(_valve_map(ctx, "variable", scn.variable, vg))
    const = run_sweep(scn.constant, freq, cg.spring_lb_in, cg.added_weight_lb)
    sec.add(_bode(const, "Constant-stroke machine: one curve per spring constant and added "
                         "weight; the stroke rises toward the beam's resonance, below this "
                         "range of crank speeds."))
    ctx.results["sweep.bode"] = (by_damping, by_valve, const)
    at_valves = run_sweep(scn.variable, vg.freq_cpm, vg.spring_lb_in, vg.added_weight_lb,
                    valve_deg=vg.valve_deg)
    cmd_v = (f"shakerctl sweep --machine variable --freq {_cli_list(vg.freq_cpm)} "
             f"--spring {_cli_list(vg.spring_lb_in)} --weight {_cli_list(vg.added_weight_lb)} "
             f"--valve {_cli_list(vg.valve_deg)} --json")
    sec.add(records_table(at_valves.summary(), "Variable machine at the test points "
                           "(valve angles through the valve law)", "sweep.variable.valve",
                           SWEEP_COLS, f"same numbers: {cmd_v}"))
    at_tests = run_sweep(scn.constant, cg.freq_cpm, cg.spring_lb_in, cg.added_weight_lb)
    cmd_c = (f"shakerctl sweep --machine constant --freq {_cli_list(cg.freq_cpm)} "
             f"--spring {_cli_list(cg.spring_lb_in)} --weight {_cli_list(cg.added_weight_lb)} "
             "--json")
    sec.add(records_table(at_tests.summary(), "Constant machine at the test points",
                           "sweep.constant", SWEEP_COLS[:3] + SWEEP_COLS[5:],
                           f"same numbers: {cmd_c}"))
    ctx.results["sweep.tables"] = (at_valves, at_tests)
    return sec


def _thesis(ctx: Context) -> ThesisComparison:
    res: ThesisComparison = ctx.get("thesis", lambda: compare_thesis(ctx.scenario))
    return res


THESIS_SOURCE = "shakerctl.analyses.thesis.compare.compare_thesis -> ThesisComparison"


def thesis_section(ctx: Context) -> Section:
    sec = Section("thesis", "The thesis reproduced")
    res = _thesis(ctx)
    sec.sources.append(THESIS_SOURCE)
    sm = res.summary()
    sec.add(Para("Each thesis table beside this project's model, with the errors.  Table 4: the "
                 "constant machine's closed form; Tables 5-6: the damping coefficients the "
                 "thesis fitted, against the inverse applied to the measured strokes; Table 7: "
                 "a python-control time-domain simulation to steady state."))
    head = sm.get("headline") or {}
    sec.add(kv_table("Worst errors against each thesis table", head.items(),
                     "same numbers: shakerctl compare --json (headline)", "thesis.headline"))
    sec.add(figure(figures.legends_off_data(res.plot()),
                   "Table 4 (model vs thesis), Tables 5-6 (inverse vs printed "
                   "coefficients; stroke deviations) and the measured points."))
    t4 = sm.get("table4") or {}
    sec.add(table("Table 4 (constant machine): thesis vs this model",
                  T4_COLS, [[r.get(c) for c in T4_COLS] for r in t4.get("rows", [])],
                  f"{t4.get('points')} points; residuals are thesis - model; largest stroke "
                  f"residual {fmt(t4.get('worst_stroke_error_in'), 'stroke_residual_in')} in, "
                  "largest acceleration residual "
                  f"{fmt(t4.get('worst_accel_rel_error'), 'accel_rel_residual')}",
                  "thesis.table4"))
    t56 = sm.get("tables5_6") or {}
    if t56.get("finding"):
        sec.add(Para(str(t56["finding"]), "finding"))
    rows56 = t56.get("rows", [])
    sec.add(table("Tables 5-6 (variable machine): printed damping coefficients vs the inverse "
                  "of the measured strokes", T56_COLS,
                  [[r.get(c) for c in T56_COLS] for r in rows56],
                  f"{t56.get('points')} points, {t56.get('points_with_measured_stroke')} with a "
                  f"measured stroke; {t56.get('inconsistent_with_printed_precision')} "
                  "inconsistent with the printed precision, "
                  f"{t56.get('inconsistent_with_gauge_resolution')} with the gauge resolution",
                  "thesis.tables5_6"))
    expl = [[r.get("freq_cpm"), r.get("added_weight_lb"), r.get("valve_deg"),
             r.get("explanation")] for r in rows56 if r.get("explanation")]
    if expl:
        sec.add(table("Tables 5-6: explanation of every disagreeing point",
                      ["freq_cpm", "added_weight_lb", "valve_deg", "explanation"], expl,
                      key="thesis.tables5_6.explanations"))
    groups = t56.get("groups") or []
    if groups:
        sec.blocks.extend(summary_blocks({"groups": groups}, "Tables 5-6", "thesis.groups"))
    t7 = sm.get("table7") or {}
    cols7 = [c for c in T7_COLS if any(c in r for r in t7.get("rows", []))]
    sec.add(table("Table 7 (variable machine): thesis's integration vs this project's "
                  "simulation and FRF", cols7, [[r.get(c) for c in cols7]
                                                for r in t7.get("rows", [])],
                  "largest stroke difference from the thesis "
                  f"{fmt(t7.get('worst_stroke_td_vs_thesis_in'), 'stroke_residual_in')} in; "
                  "simulation vs frequency response: stroke "
                  f"{fmt(t7.get('worst_stroke_td_vs_frf_rel'), 'stroke_rel')}, acceleration "
                  f"{fmt(t7.get('worst_accel_td_vs_frf_rel'), 'accel_rel')}",
                  "thesis.table7"))
    return sec


T4_COLS = ("freq_cpm", "spring_lb_in", "added_weight_lb", "stroke_thesis_pp_in",
           "stroke_model_pp_in", "stroke_residual_in", "accel_thesis_0p_in_s2",
           "accel_model_0p_in_s2", "accel_rel_residual")
T56_COLS = ("freq_cpm", "added_weight_lb", "valve_deg", "damping_thesis_lb_s_in",
            "stroke_measured_pp_in", "stroke_from_printed_pp_in", "residual_in",
            "residual_32nds", "damping_inverse_lb_s_in", "damping_rel_deviation",
            "consistent_printed", "apparent_freq_cpm")
T7_COLS = ("freq_cpm", "added_weight_lb", "valve_deg", "damping_lb_s_in",
           "stroke_thesis_pp_in", "stroke_td_pp_in", "stroke_frf_pp_in",
           "accel_thesis_0p_in_s2", "accel_td_0p_in_s2", "accel_frf_0p_in_s2")
MC_COLS = ("freq_cpm", "spring_lb_in", "added_weight_lb", "stroke_measured_pp_in",
           "stroke_model_pp_in", "stroke_thesis_pp_in", "stroke_model_residual_in",
           "stroke_thesis_residual_in", "accel_measured_0p_in_s2", "accel_model_0p_in_s2",
           "accel_thesis_0p_in_s2", "accel_model_rel_residual", "accel_thesis_rel_residual")
MV_COLS = ("freq_cpm", "added_weight_lb", "valve_deg", "stroke_measured_pp_in",
           "damping_thesis_lb_s_in", "stroke_model_pp_in", "stroke_model_residual_in",
           "damping_valve_lb_s_in", "stroke_valve_pp_in", "stroke_thesis_pp_in",
           "damping_inverse_lb_s_in", "accel_measured_0p_in_s2", "accel_model_0p_in_s2",
           "accel_valve_0p_in_s2", "accel_thesis_0p_in_s2")


def _diff(rows: list[dict[str, Any]], a: str, b: str) -> list[float | None]:
    """``a - b`` per row for plotting (None where either is missing)."""
    out: list[float | None] = []
    for r in rows:
        x, y = r.get(a), r.get(b)
        if isinstance(x, int | float) and isinstance(y, int | float) and x == x and y == y:
            out.append(float(x) - float(y))
        else:
            out.append(None)
    return out


def measured_section(ctx: Context) -> Section:
    sec = Section("measured", "Measured vs model")
    res = _thesis(ctx)
    sec.sources.append(THESIS_SOURCE + " .measured (MeasuredComparison)")
    meas = ctx.scenario.measurement
    rows = list(res.measured.summary().get("rows", []))
    sec.add(Para(f"Every measured point (Kramer (1967) Tables 1, 3, 8, 11, 12) against this "
                 f"model and the thesis's theory.  Readings are quantised: strokes to "
                 f"{fmt(meas.stroke_resolution_in, 'stroke_pp_in')} in (bolt-head gauge), "
                 "accelerations to "
                 f"{fmt(meas.accel_resolution_in_s2, 'accel_0p_in_s2')} in/s^2 (0.25 g, "
                 "Visicorder chart); the "
                 "grey bands in the residual plots are +/- one resolution step."))
    const = [r for r in rows if not _has_valve_angle(r)]
    var = [r for r in rows if _has_valve_angle(r)]
    if const:
        sec.add(table("Constant machine: measured vs this model vs the thesis's theory "
                      "(Table 4)", MC_COLS, [[r.get(c) for c in MC_COLS] for r in const],
                      "residuals are measured minus predicted; accelerations relative to the "
                      "measured value",
                      "measured.constant"))
        sec.add(figure(figures.residual_figure([
            {"x": [r["freq_cpm"] for r in const],
             "y": [r.get("stroke_model_residual_in") for r in const],
             "groups": [f"K {r['spring_lb_in']:g} lb/in, W {r['added_weight_lb']:g} lb"
                        for r in const],
             "band": meas.stroke_resolution_in, "xlabel": "crank speed (cpm)",
             "ylabel": "stroke: measured - model (in)"},
            {"x": [r["freq_cpm"] for r in const],
             "y": _diff(const, "accel_measured_0p_in_s2", "accel_model_0p_in_s2"),
             "groups": [f"K {r['spring_lb_in']:g} lb/in, W {r['added_weight_lb']:g} lb"
                        for r in const],
             "band": meas.accel_resolution_in_s2, "xlabel": "crank speed (cpm)",
             "ylabel": "acceleration: measured - model (in/s^2)"},
        ], "Constant machine: residuals against frequency (band: one resolution step)"),
            "Constant machine residuals against frequency; the measured accelerations are "
            "2-3 times the linear model's."))
    if var:
        sec.add(table("Variable machine: measured vs this model (printed Tables 5-6 "
                      "coefficient, and the valve law) vs the thesis's theory (Table 7)",
                      MV_COLS, [[r.get(c) for c in MV_COLS] for r in var],
                      "this model: with the thesis's fitted C; valve law: with the valve "
                      "law C(angle); C from measured stroke: the C that reproduces the measured "
                      "stroke (a dash where none can, see the next table); residuals are "
                      "measured minus model", "measured.variable"))
        notes = [[r.get("freq_cpm"), r.get("added_weight_lb"), r.get("valve_deg"), r["note"]]
                 for r in var if r.get("note")]
        if notes:
            sec.add(table("Variable machine: strokes no viscous damper can give",
                          ["freq_cpm", "added_weight_lb", "valve_deg", "note"], notes,
                          key="measured.variable.notes"))
        grp = [f"W {r['added_weight_lb']:g} lb" for r in var]
        panels = []
        for xkey, xlabel in (("freq_cpm", "crank speed (cpm)"), ("valve_deg",
                                                                  "valve angle (deg)")):
            panels.append({"x": [r[xkey] for r in var],
                           "y": _diff(var, "stroke_measured_pp_in", "stroke_valve_pp_in"),
                           "groups": grp, "band": meas.stroke_resolution_in,
                           "xlabel": xlabel, "ylabel": "stroke: measured - valve-law model (in)"})
        sec.add(figure(figures.residual_figure(panels, "Variable machine: stroke residuals of "
                                                       "the valve-law model"),
                       "Variable machine: stroke residuals (valve-law damping) against "
                       "frequency and valve angle; band: one resolution step (1/32 in)."))
        panels = []
        for xkey, xlabel in (("freq_cpm", "crank speed (cpm)"), ("valve_deg",
                                                                  "valve angle (deg)")):
            panels.append({"x": [r[xkey] for r in var],
                           "y": [r.get("stroke_model_residual_in") for r in var],
                           "groups": grp, "band": meas.stroke_resolution_in,
                           "xlabel": xlabel,
                           "ylabel": "stroke: measured - model (printed C) (in)"})
        sec.add(figure(figures.residual_figure(panels, "Variable machine: stroke residuals "
                                                       "with the thesis's fitted coefficients"),
                       "Variable machine: stroke residuals with the printed Tables 5-6 "
                       "coefficients (where the thesis printed one)."))
    return sec


def measured_model_section(ctx: Context) -> Section:
    """Every machine's measured readings against its own model as the scenario describes it
    (:func:`shakerctl.analyses.measured_model.measured_vs_model`): a table per machine and its
    residuals against crank speed."""
    from shakerctl.analyses.measured import load_measured, machine_valves
    from shakerctl.analyses.measured_model import measured_vs_model

    sec = Section("measured", "Measured vs model")
    sec.sources.append("shakerctl.analyses.measured_model.measured_vs_model -> "
                       "MeasuredVsModel")
    scn = ctx.scenario
    meas = scn.measurement
    data = load_measured(ctx.data_path or scn.data["measured"], machines=machine_valves(scn))
    res = ctx.get("measured_model", lambda: measured_vs_model(data, scn))
    sec.add(Para("Every measured reading against the machine's linear model as the scenario "
                 "describes it (the valve law's damping at the reading's angle, no parameter "
                 "fitted; the diagnosis below explains what is left).  Readings are quantised: "
                 f"strokes to {fmt(meas.stroke_resolution_in, 'stroke_pp_in')} in, "
                 f"accelerations to {fmt(meas.accel_resolution_in_s2, 'accel_0p_in_s2')} "
                 "in/s^2; the grey bands in the residual plots are +/- one resolution step."))
    cols = ["freq_cpm", "spring_lb_in", "added_weight_lb", "valve_deg",
            "stroke_measured_pp_in", "stroke_model_pp_in", "stroke_model_residual_in",
            "accel_measured_0p_in_s2", "accel_model_0p_in_s2", "accel_log_ratio"]
    for name, mr in res.machines.items():
        s = mr.summary()
        rows = s["rows"]
        has_valve = scn.machine(name).valve is not None
        use = [c for c in cols if has_valve or c != "valve_deg"]
        sec.add(table(f"{name}: measured vs this model ({s['points']} readings; stroke rms "
                      f"{fmt(s['stroke_rms_in'], 'stroke_pp_in')} in, mean "
                      f"{fmt(s['stroke_mean_in'], 'stroke_pp_in')} in; acceleration ln-rms "
                      f"{fmt(s['accel_log_rms'], 'accel_log_rms')})", use,
                      [[r.get(c) for c in use] for r in rows],
                      "residuals are measured minus model; the acceleration as "
                      "ln(measured / model)", f"measured.{name}"))
        groups = [f"K {r['spring_lb_in']:g} lb/in, W {r['added_weight_lb']:g} lb"
                  for r in rows]
        sec.add(figure(figures.residual_figure([
            {"x": [r["freq_cpm"] for r in rows], "y": [r["stroke_model_residual_in"] for r in rows],
             "groups": groups, "band": meas.stroke_resolution_in,
             "xlabel": "crank speed (cpm)", "ylabel": "stroke: measured - model (in)"},
            {"x": [r["freq_cpm"] for r in rows], "y": [r["accel_log_ratio"] for r in rows],
             "groups": groups, "xlabel": "crank speed (cpm)",
             "ylabel": "acceleration: ln(measured / model)"},
        ], f"{name}: residuals against frequency (band: one resolution step)"),
            f"{name} machine: measured minus model stroke, and the log ratio of the "
            "accelerations, against crank speed."))
    return sec
