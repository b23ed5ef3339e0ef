"""The fitted model beside the linear one: the extended sweep of the diagnosis's chosen model.

The diagnosis section's result names a chosen model per machine; its
:meth:`~shakerctl.analyses.diagnose.result.MachineDiagnosis.fitted_model` is the model
``shakerctl diagnose --save`` writes, and
:func:`shakerctl.analyses.extended_sweep.run_extended_sweep` (the extended sweep of
``shakerctl sweep`` with a saved fit) gives its periodic steady states beside the linear
sweep.  The report sweeps a few valve angles over the test speeds' band.
"""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING, Any

import numpy as np

from shakerctl.report import figures
from shakerctl.report.sections import Para, Section, figure, fmt, kv_table, table
from shakerctl.report.summary import physical_causes, stroke_difference

if TYPE_CHECKING:
    from shakerctl.report.context import Context

FREQ_CPM = (300.0, 540.0, 49)
"""The band swept (from, to, points): the thesis's test speeds (325 to 535 cpm)."""
VALVE_DEG = (0.0, 50.0, 60.0, 70.0)
"""Valve angles swept (of the thesis's tested ones): open, two between, closed."""
SPEED_CPM = 408.0
"""The crank speed the table compares the two models at."""


def fitted_sweep(ctx: Context, diagnosis: Any, machine: str = "variable") -> Any:
    """The extended sweep of ``machine``'s chosen model (kept as ``fitted_sweep``), or None
    when the chosen model is the linear one."""
    from shakerctl.model.fitted_toml import FittedSource

    md = diagnosis.machines.get(machine)
    if md is None or ctx.data_path is None:
        return None
    digest = hashlib.sha256(ctx.data_path.read_bytes()).hexdigest()
    return sweep_of_fit(ctx, md.fitted_model(FittedSource(ctx.data_path.name, digest)),
                        machine)


def sweep_of_fit(ctx: Context, fm: Any, machine: str = "variable") -> Any:
    """The extended sweep of a fitted model of ``machine`` (a
    :class:`~shakerctl.model.fitted_toml.FittedModel`, as ``diagnose --save`` writes it) over
    :data:`FREQ_CPM` and :data:`VALVE_DEG`, or None when the model is the linear one."""
    from shakerctl.analyses.extended_sweep import run_extended_sweep

    if not fm.is_extended:
        return None
    scn = ctx.scenario
    lo, hi, n = FREQ_CPM
    freq = np.unique(np.append(np.linspace(lo, hi, int(n)), SPEED_CPM))
    return ctx.get("fitted_sweep", lambda: run_extended_sweep(
        scn.machine(machine), fm, scn.measurement, freq, scn.grid(machine).spring_lb_in[:1],
        (0.0,), valve_deg=VALVE_DEG))


def fitted_sweep_section(ctx: Context, diagnosis: Any, machine: str = "variable") -> Section:
    from shakerctl.analyses.extended_sweep_plot import plot_bode

    sub = Section(f"diagnosis-{machine}-fitted", "The fitted model beside the linear one")
    res = fitted_sweep(ctx, diagnosis, machine)
    if res is None:
        sub.add(Para(f"The chosen model of the {machine} machine is the linear one: there is "
                     "no fitted model to sweep.", "note"))
        return sub
    lin = res.linear
    c = res.counts()
    best = diagnosis.machines[machine].best_effect
    sub.add(Para(
        f"The {machine} machine's chosen model, which adds {physical_causes(best)} to the "
        f"linear one, swept like the linear model at {len(lin.valve_deg)} valve angles from "
        f"{fmt(lin.freq_cpm[0], 'freq_cpm')} to {fmt(lin.freq_cpm[-1], 'freq_cpm')} cpm on "
        "the beam spring of "
        f"{fmt(lin.spring_lb_in[0], 'spring_lb_in')} lb/in, no added weight: the periodic "
        "steady state of its equations at each point, beside the linear model with the same "
        "fitted beam damping.  A reading-only gain of the fit (of the accelerometer) does not "
        "change the strokes and is left out."))
    sub.add(kv_table("Steady states of the fitted model", [
        ("points", c["points"]), ("periodic_points", c["periodic"]),
        ("stable_points", c["stable"]), ("unstable_points", c["unstable"]),
        ("jump_points", c["jumps"]), ("largest_stroke_difference_rel", stroke_difference(res)),
    ], "a point is periodic when its steady state repeats every revolution; stable when it "
       "returns to it after a disturbance (Floquet multipliers); a jump, when the stroke "
       "changes by more than a fifth from the previous speed", f"diagnosis.{machine}.fitted"))
    n = int(np.argmin(np.abs(lin.freq_cpm - SPEED_CPM)))
    rows = [[lin.valve_deg[m], lin.stroke_pp_in[0, 0, m, n], res.stroke_pp_in[0, 0, m, n],
             res.stroke_pp_in[0, 0, m, n] / lin.stroke_pp_in[0, 0, m, n] - 1.0]
            for m in range(len(lin.valve_deg))]
    sub.add(table(f"Stroke at {fmt(lin.freq_cpm[n], 'freq_cpm')} cpm, linear and fitted model",
                  ["valve_deg", "stroke_linear_pp_in", "stroke_fitted_pp_in",
                   "stroke_difference_rel"], rows, key=f"diagnosis.{machine}.fitted_speed"))
    fig = plot_bode(res, title="Bode family, linear (solid) and fitted (dashed) model, "
                               f"{machine} machine")
    figures.plain_log_ticks(fig.axes[0])
    fig = figures.legends_off_data(fig, {"linear": "linear model",
                                         f"extended ({res.fitted.model})": "fitted model"})
    sub.add(figure(fig,
                   "Stroke against crank speed, linear (solid) and fitted model (dashed), one "
                   "colour per valve angle; crosses mark a fitted point with no steady state "
                   "that repeats every revolution, open circles a jump "
                   f"({c['points'] - c['periodic']} of {c['points']} points not periodic).  "
                   "Below: the linear model's phase."))
    return sub
