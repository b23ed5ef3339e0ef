"""Report sections wired to the diagnosis and the valve schedule.

Like :mod:`shakerctl.report.analyses`: each builder runs the analysis through the entry point
its CLI command uses and renders only the result object's ``summary()``, fields and ``plot()``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Any

from shakerctl.analyses.diagnose import diagnose
from shakerctl.analyses.schedule import DEFAULT_FREQ_CPM, schedule
from shakerctl.report import figures
from shakerctl.report.analyses import records_table
from shakerctl.report.fitted_sweep import fitted_sweep_section
from shakerctl.report.sections import (
    Para,
    Pre,
    Section,
    Table,
    figure,
    fmt,
    kv_table,
    label,
    table,
)
from shakerctl.report.summary import fitted_machine, machine_words, valved_machines

if TYPE_CHECKING:
    from shakerctl.report.context import Context


def _g(value: Any) -> str:
    """An input setting (ramp, frequency) as typed: ``0.3``, ``408``."""
    return f"{float(value):g}"


def _params_text(params: dict[str, Any]) -> str:
    return ", ".join(f"{label(k)} = {fmt(v, k)}" for k, v in params.items()) or "(none)"


def _effect(name: str) -> str:
    """An effect of the diagnosis catalogue in words: ``clearance + sensor gain``."""
    return name.replace("+", " + ").replace("_", " ")


def _cause_table(caption: str, headers: list[str], rows: list[list[Any]], note: str = "",
                 key: str = "") -> Table:
    """A table whose first column names an effect: shown in words, the name in ``data-field``."""
    t = table(caption, headers, [[_effect(str(r[0])), *r[1:]] for r in rows], note, key)
    return replace(t, row_keys=tuple(str(r[0]) for r in rows))


def diagnosis_section(ctx: Context) -> Section:
    sec = Section("diagnosis", "Diagnosis")
    data_path = ctx.data_path
    if data_path is None:
        sec.missing.append("measured data (data.measured)")
        sec.add(Para("The diagnosis: the scenario names no measured data (data.measured) and "
                     "no --data was given, so this part is left out.", "missing"))
        return sec
    sec.sources.append("shakerctl.analyses.diagnose.diagnose -> Diagnosis")
    res = ctx.get("diagnose", lambda: diagnose(data_path, ctx.scenario))
    from shakerctl.model.scenario import default_scenario_path

    cmd = "shakerctl diagnose --json"
    if ctx.data_given or ctx.scenario.source != default_scenario_path().resolve():
        cmd = (f"shakerctl diagnose {data_path.name} --scenario "
               f"{ctx.scenario.source.name} --json")
    sm = res.summary()
    sec.add(Para("The baseline is the shared linear model with light beam damping (and, for "
                 "a machine with a valve, one damping coefficient per valve angle); each effect "
                 "of the catalogue is fitted on top of it, scored against the measurement "
                 "resolution with a penalty for extra parameters, and cross-validated leaving "
                 "one frequency out."))
    for machine, msum in sm.items():
        md = res.machines[machine]
        sub = Section(f"diagnosis-{machine}", machine_words(machine))
        best = msum["best_effect"]
        chosen = md.chosen
        if best == "none":
            sub.add(Para("Named cause: none - no candidate improves the fit by more than its "
                         "extra parameters and the measurement noise explain.", "finding"))
        else:
            sub.add(Para(f"Named cause: {_effect(best)} ({chosen.physics}); fitted "
                         f"{_params_text(chosen.params)}.", "finding"))
        und = [e for e in md.undecided if e != best]
        if und:
            sub.add(Para("Not separable from it by these data (score within the margin): "
                         + ", ".join(_effect(e) for e in und) + ".", "note"))
        b = msum["baseline"]
        g = msum["gain"]
        chosen_m = chosen.metrics()
        base_t = table("Baseline vs the extended model", ["model", "stroke_rms_in",
                                                          "accel_log_rms", "cv_stroke_rms_in"],
                       [["baseline", b["stroke_rms_in"], b["accel_log_rms"],
                         b["cv_stroke_rms_in"]],
                        [f"extended: {_effect(best)}", chosen_m["stroke_rms_in"],
                         chosen_m["accel_log_rms"], chosen_m["cv_stroke_rms_in"]]],
                       f"same numbers: {cmd} ({machine})", f"diagnosis.{machine}.baseline")
        sub.add(replace(base_t, row_keys=("baseline", f"extended: {best}")))
        sub.add(kv_table("Gain (baseline over extended)", g.items(),
                         key=f"diagnosis.{machine}.gain"))
        sub.add(_cause_table("Candidate causes, best first",
                             ["effect", "params", "stroke_rms_in", "accel_log_rms",
                              "cv_stroke_rms_in", "score", "score_tolerance"],
                             [[c["effect"], _params_text(c["params"]), c["stroke_rms_in"],
                               c["accel_log_rms"], c["cv_stroke_rms_in"], c["score"],
                               c["score_tolerance"]]
                              for c in msum["candidates"]],
                             key=f"diagnosis.{machine}.candidates"))
        if chosen.estimates:
            sub.add(table(f"Fitted parameters of the chosen model ({_effect(best)})",
                          ["parameter", "valve_deg", "value", "standard error", "lower bound",
                           "upper bound"],
                          [[label(e.name), e.group, e.value, e.stderr, e.min, e.max]
                           for e in chosen.estimates], key=f"diagnosis.{machine}.estimates"))
        p = md.problem
        sub.add(table("Per point: measured, baseline and extended model",
                      ["freq_cpm", "spring_lb_in", "added_weight_lb", "valve_deg",
                       "stroke_measured_pp_in", "stroke_baseline_pp_in",
                       "stroke_extended_pp_in", "accel_measured_0p_in_s2",
                       "accel_baseline_0p_in_s2", "accel_extended_0p_in_s2"],
                      [[p.freq[i], p.spring[i], p.weight[i], p.valve[i], p.stroke[i],
                        md.baseline.stroke_model[i], chosen.stroke_model[i], p.accel[i],
                        md.baseline.accel_model[i], chosen.accel_model[i]]
                       for i in range(p.n)], "strokes in p-p, accelerations in/s^2 0-p",
                      f"diagnosis.{machine}.points"))
        sec.subsections.append(sub)
    swept = fitted_machine(ctx, res)
    if swept is not None:  # the fitted model beside the linear one
        sec.subsections.append(fitted_sweep_section(ctx, res, swept))
    names = {f"chosen: {md.best_effect}": f"chosen: {_effect(md.best_effect)}"
             for md in res.machines.values()}
    sec.add(figure(figures.legends_off_data(res.plot(), names),
                   "Before and after: residuals of the baseline and of the chosen "
                   "model (stroke in units of the 1/32 in resolution; "
                   "acceleration as ln(measured/model))."))
    report = getattr(res, "report", None)
    if callable(report):
        text = str(report())
        # file names only: the report must not depend on where the repository lives
        for path in (ctx.data_path, ctx.scenario.source):
            if path is not None:
                text = text.replace(str(path), path.name)
        sec.add(Pre(text, "The diagnosis, as shakerctl diagnose prints it"))
    return sec


SCHEDULE_RAMPS = ((0.3, 1.4, 8.0), (0.3, 1.4, 1.0))
"""Ramps scheduled in the report: the README's ramp, and a fast one where the slew limit binds."""


def _timing(what: str, seconds: dict[str, Any]) -> Para:
    """Wall-clock timings: shown, but not part of the deterministic content."""
    parts = ", ".join(f"{k} {float(v):.3g} s" for k, v in seconds.items() if v is not None)
    return Para(f"{what}: {parts} (wall-clock time of this report's run).", "timing")


def schedule_section(ctx: Context) -> Section:
    sec = Section("schedule", "Valve schedule")
    sec.sources.append("shakerctl.analyses.schedule.schedule -> ValveSchedule")
    sec.add(Para("A valve program for a target stroke ramp (Kramer (1967), recommendation 5): "
                 "a convex program (cvxpy, sequential convex programming) on an envelope model "
                 "of the shared state-space model, played into a time-domain simulation; "
                 "compared with the naive program (invert the steady-state stroke-valve map "
                 "point by point, clip to the slew limit)."))
    first, *others = valved_machines(ctx)
    _schedules(ctx, sec, first, "")
    for machine in others:  # every other machine with a valve: its ramps after the first's
        _schedules(ctx, sec, machine, f"{machine}.")
    return sec


def _schedules(ctx: Context, sec: Section, machine: str, tag: str) -> None:
    """The ramps of :data:`SCHEDULE_RAMPS` scheduled on ``machine``, into ``sec`` (``tag``
    keys the results and tables of a machine after the first)."""
    freq = DEFAULT_FREQ_CPM
    compare_rows = []
    flag = "" if not tag else f" --machine {machine}"
    for n, ramp in enumerate(SCHEDULE_RAMPS):
        res = schedule(ramp, freq_cpm=freq, added_weight_lb=0.0, scenario=ctx.scenario,
                       machine=machine)
        ctx.results[f"schedule.{tag}{n}"] = res
        sm = res.summary()
        tgt = sm["target"]
        ramp_txt = f"{_g(ramp[0])}:{_g(ramp[1])}:{_g(ramp[2])}"
        cmd = (f"shakerctl schedule --ramp {ramp_txt} --freq {_g(freq)} --weight 0{flag} "
               "--json")
        sub = Section(f"schedule-{tag.replace('.', '-')}{n + 1}",
                      f"Ramp from {_g(tgt['start'])} to {_g(tgt['end'])} "
                      f"in p-p over {_g(tgt['seconds'])} s at {_g(sm['freq_cpm'])} cpm, "
                      f"{_g(sm['added_weight_lb'])} lb added"
                      + (f", machine {machine}" if tag else ""))
        rows = [
            ("freq_cpm", sm["freq_cpm"]), ("added_weight_lb", sm["added_weight_lb"]),
            ("spring_lb_in", sm["spring_lb_in"]), ("model", sm["model"]),
            ("profile", sm["profile"]), ("target_start_pp_in", tgt["start"]),
            ("target_end_pp_in", tgt["end"]), ("ramp_s", tgt["seconds"]),
            ("hold_s", tgt.get("hold_s")),
            ("reachable_low_pp_in", sm["reachable_pp_in"][0]),
            ("reachable_high_pp_in", sm["reachable_pp_in"][1]),
            ("rms_error_in", sm["rms_error_in"]), ("rms_error_rel", sm["rms_error_rel"]),
            ("max_error_in", sm.get("max_error_in")),
            ("max_rate_deg_s", sm["max_rate_deg_s"]),
            ("rate_limit_deg_s", sm["rate_limit_deg_s"]),
            ("solver", sm["solver"]), ("scp_iterations", sm.get("scp_iterations")),
            ("status", sm["status"]),
        ]
        sub.add(kv_table("Schedule summary (simulated against target, after the first two "
                         "shaking cycles)", rows, f"same numbers: {cmd}",
                         f"schedule.{tag}{n}.summary"))
        naive = sm.get("naive") or {}
        if naive:
            sub.add(table("Convex schedule vs the naive program (both simulated)",
                          ["program", "rms_error_in", "rms_error_rel", "max_error_in",
                           "max_rate_deg_s"],
                          [["convex (SCP)", sm["rms_error_in"], sm["rms_error_rel"],
                            sm.get("max_error_in"), sm["max_rate_deg_s"]],
                           ["naive", naive.get("rms_error_in"), naive.get("rms_error_rel"),
                            naive.get("max_error_in"), naive.get("max_rate_deg_s")]],
                          key=f"schedule.{tag}{n}.naive"))
            compare_rows.append([ramp_txt, sm["rms_error_in"], naive.get("rms_error_in"),
                                 sm["max_rate_deg_s"], sm["status"]])
        for u in sm.get("unreachable") or []:
            sub.add(Para("Unreachable: " + "; ".join(f"{k} {fmt(v)}" for k, v in u.items()),
                         "finding"))
        sub.add(figure(figures.legends_off_data(res.plot()),
                       "Target, predicted (envelope model) and simulated stroke, "
                       "and the valve angle, against time."))
        samples = sm.get("samples") or []
        if samples:
            cols = tuple(samples[0].keys())
            sub.add(records_table(samples, "Per shaking cycle", f"schedule.{tag}{n}.samples",
                                  cols))
        for note in sm.get("notes") or []:
            sub.add(Para(str(note), "note"))
        sub.add(_timing("Timings", {"solve": sm.get("solve_s"),
                                    "simulation": sm.get("simulate_s")}))
        sec.subsections.append(sub)
    if compare_rows:
        sec.add(table("Ramps scheduled" + (f", machine {machine}" if tag else ""),
                      ["ramp start:end:seconds", "RMS error convex (in)",
                                          "RMS error naive (in)", "largest rate (deg/s)",
                                          "status"], compare_rows, key=f"schedule.{tag}ramps"))
