"""`stroke_control()`: closed-loop stroke control along a ramp, verified under plant mismatch.

Plant (:mod:`.plant`): the stroke envelope linearised about operating points along the ramp,
with the envelope detector's lag and the measurement and actuation dead times.  Controller
(:mod:`.design`): a PI at each of :data:`N_POINTS` operating points (evenly spaced in valve
angle between the ramp's start and end), gain-scheduled on the target stroke (the gains
interpolated in log between the points; where the interpolated gains at the stroke midway
between two points miss a margin, that midpoint is designed and added, up to
:data:`MAX_REFINE` passes), added to the
open-loop schedule's valve program (:func:`shakerctl.analyses.schedule.schedule`) as
feedforward.  Verification (:mod:`.simulation`): the closed loop and the open-loop schedule,
both on the same plants: the nominal one and the mismatched ones of :data:`DAMPING_SCALES`
(the valve's damping law scaled by -30 % and +30 %, the controller and the feedforward
unaware); with a saved fitted model (``[fitted.MACHINE]``, :meth:`Scenario.fitted`) the
plant is the extended model with the fitted effect, its parameters moved by one standard
error (down with the lower damping, up with the higher), else the network's realisation.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Recommendation 5 (a programmed valve for a controlled rate of change of stroke).
python-control developers. python-control.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.control.design import (
    PointDesign,
    design_point,
    evaluate,
    gain_table,
)
from shakerctl.analyses.control.plant import linearise
from shakerctl.analyses.control.result import CaseRun, StrokeControl
from shakerctl.analyses.control.simulation import (
    Loop,
    Machine,
    extended_machine,
    linear_machine,
    rms_rel,
    simulate,
)
from shakerctl.analyses.defaults import DEFAULT_FREQ_CPM, DEFAULT_HOLD_S, DEFAULT_RATE_DEG_S
from shakerctl.analyses.schedule import ramp_profile, schedule
from shakerctl.analyses.schedule.core import SKIP_CYCLES
from shakerctl.analyses.schedule.fitted import from_fitted, planning_envelope
from shakerctl.analyses.schedule.realisation import (
    configuration,
    lpv_realisation,
    valved_machine,
)
from shakerctl.effects import EFFECTS, Effect
from shakerctl.errors import InputError
from shakerctl.model.fitted_toml import FittedModel
from shakerctl.model.params import ValveParams
from shakerctl.model.scenario import Scenario, load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.model.valve import damping_lb_s_in

N_POINTS = 9  #: scheduled operating points along the ramp (to start with)
MAX_REFINE = 3  #: passes adding the midpoints where the interpolated gains miss the margins
MAX_POINTS = 40
DAMPING_SCALES = (0.7, 1.3)  #: the mismatched damping laws (the valve's C times these)

Arr = NDArray[np.float64]


def scaled_valve(valve: ValveParams, scale: float) -> ValveParams:
    """The valve law with its damping scaled by ``scale`` at every angle (both terms of
    ``C = c_floor + c_orifice / (a + a_leak)^n``)."""
    return replace(valve, c_floor_lb_s_in=valve.c_floor_lb_s_in * scale,
                   c_orifice_lb_s_in=valve.c_orifice_lb_s_in * scale)


def shifted_effect(fm: FittedModel, sigmas: float) -> tuple[Any, dict[str, dict[str, float]]]:
    """The fitted effects with every parameter moved by ``sigmas`` standard errors (kept
    within the effect's fitting bounds; a parameter without a standard error stays)."""
    out: list[Effect] = []
    params: dict[str, dict[str, float]] = {}
    for eff in fm.effects:
        est = fm.estimates.get(eff.name, {})
        vals = eff.params()
        for par in EFFECTS[eff.name].parameters:
            se = est[par.name].stderr if par.name in est else None
            if se is not None and np.isfinite(se):
                vals[par.name] = par.clip(vals[par.name] + sigmas * se)
        out.append(EFFECTS[eff.name].from_params(vals))
        params[eff.name] = vals
    effect: Any = None if not out else (out[0] if len(out) == 1 else tuple(out))
    return effect, params


def _validate(ramp: tuple[float, float, float], freq_cpm: float, rate: float,
              hold_s: float) -> None:
    start, end, seconds = ramp
    if not all(np.isfinite(v) for v in ramp) or start <= 0 or end <= 0 or seconds <= 0:
        raise InputError(f"--ramp: strokes and time must be positive and finite, got {ramp!r}")
    if not freq_cpm > 0:
        raise InputError(f"--freq: must be positive, got {freq_cpm!r} cpm")
    if not rate > 0:
        raise InputError(f"--rate-limit: must be positive, got {rate!r} deg/s")
    if not hold_s >= 0:
        raise InputError(f"--hold: must be zero or positive, got {hold_s!r} s")


def stroke_control(ramp: tuple[float, float, float], *, freq_cpm: float = DEFAULT_FREQ_CPM,
                   rate_limit_deg_s: float = DEFAULT_RATE_DEG_S,
                   hold_s: float = DEFAULT_HOLD_S, scenario: Scenario | None = None,
                   machine: str | None = None, model: str = "auto") -> StrokeControl:
    """Design and verify the closed-loop stroke control for ``(start_pp_in, end_pp_in, s)``.

    Parameters
    ----------
    ramp
        target peak-to-peak strokes at the start and end (in) and the ramp time (s).
    freq_cpm
        crank speed, cpm.
    rate_limit_deg_s
        the valve actuator's slew limit (default: the schedule's, 90 deg in 3 s).
    hold_s
        time held at the end stroke after the ramp.
    scenario, machine
        the scenario (default: the thesis's) and its machine with a valve.
    model
        ``auto``: the scenario's fitted model of the machine (``[fitted.MACHINE]``) when it
        holds one, else the network's linear model; ``linear``: the linear model;
        ``extended``: the fitted model (an error without one).

    Returns
    -------
    StrokeControl
        the gain schedule, its margins and the verified closed-loop and open-loop runs.

    Examples
    --------
    The thesis's variable machine at 408 cpm, a stroke ramp of 0.3 to 1.4 in over 8 s on the
    linear model: the loop meets its margins and follows the ramp ten times closer than the
    open-loop program:

    >>> import shakerctl as sk
    >>> s = sk.stroke_control((0.3, 1.4, 8.0), model="linear").summary()
    >>> round(s["gain_margin_db"], 1), round(s["phase_margin_deg"], 1)
    (7.0, 48.0)
    >>> s["rms_error_rel_closed"] < 0.02 < 0.05 < s["rms_error_rel_open"]
    True

    References
    ----------
    Kramer (1967), recommendation 5; python-control ``stability_margins``.
    """
    t_start = time.perf_counter()
    _validate(ramp, freq_cpm, rate_limit_deg_s, hold_s)
    sc = scenario if scenario is not None else load_scenario()
    which = valved_machine(sc, machine)
    mach = sc.machine(which)
    assert mach.valve is not None
    if model not in ("auto", "linear", "extended"):
        raise InputError(f"--model: must be auto, linear or extended, got {model!r}")
    fm = None if model == "linear" else sc.fitted(which)
    if model == "extended" and fm is None:
        raise InputError(f"--model extended: the scenario holds no fitted model of {which!r} "
                         "(write one with `shakerctl diagnose --save FILE.toml`)",
                         path=str(sc.source))
    extended = fm is not None
    chosen = from_fitted(fm, mach.valve) if extended and fm is not None else None
    # the fitted model's valve law (refitted to its per-angle coefficients), as the schedule's
    valve = mach.valve if chosen is None or chosen.valve is None else chosen.valve
    ff = schedule(ramp, freq_cpm=freq_cpm, hold_s=hold_s, max_rate_deg_s=rate_limit_deg_s,
                  model="extended" if extended else "linear", scenario=sc, machine=which)
    spring = ff.spring_lb_in
    omega = float(cpm_to_rad_s(freq_cpm))
    period = 2.0 * np.pi / omega
    h = period / 2.0
    plan_mach = mach
    if chosen is not None:
        plan_mach = mach.with_beam_damping_ratio(chosen.beam_damping_ratio)
    env = planning_envelope(mach, spring, 0.0, omega, chosen)[2]

    # operating points: evenly spaced in angle between the ramp's start and end strokes
    lo, hi = ff.reachable_pp_in
    grid = np.linspace(0.0, valve.closed_deg, 4001)
    pp = env.steady_pp_in(damping_lb_s_in(grid, valve))
    s0, s1 = sorted((ff.start_pp_in, ff.end_pp_in))
    a0, a1 = (float(np.interp(s, pp, grid)) for s in (s0, s1))
    angles = np.linspace(a0, a1, N_POINTS)
    points = [design_point(linearise(env, valve, float(a), h)) for a in angles]
    for _ in range(MAX_REFINE + 1):  # a failing midpoint becomes a scheduled point
        table = gain_table(points)
        between: list[PointDesign] = []
        for s_mid in 0.5 * (table.stroke_pp_in[1:] + table.stroke_pp_in[:-1]):
            kp, ki = table.at(float(s_mid))
            plant = linearise(env, valve, float(np.interp(s_mid, pp, grid)), h)
            between.append(evaluate(plant, kp, ki))
        failing = [b for b in between if not b.meets]
        if not failing or len(points) >= MAX_POINTS:
            break
        points += [design_point(b.plant) for b in failing]

    start, end, seconds = ramp
    end_pp = ff.end_pp_in

    def target(t: Arr) -> Arr:
        return np.clip(ramp_profile(t, start, end, seconds, "linear"), lo, hi)

    plant_lin = lpv_realisation(*configuration(mach, spring, 0.0))
    theta0 = float(ff.valve_deg[0])
    total = seconds + hold_s
    cases_spec: list[tuple[str, float, float]] = [("nominal", 1.0, 0.0)]
    for scale in DAMPING_SCALES:
        sig = (1.0 if scale > 1 else -1.0) if extended else 0.0
        name = f"damping x{scale:g}" + (f", params {sig:+g} stderr" if extended else "")
        cases_spec.append((name, scale, sig))
    cases: list[CaseRun] = []
    for name, scale, sig in cases_spec:
        v_case = scaled_valve(valve, scale)
        params: dict[str, dict[str, float]] = {}
        m: Machine
        if extended and fm is not None:
            effect, params = shifted_effect(fm, sig)
            m = extended_machine(plan_mach.plant(spring, 0.0), v_case, omega, theta0, effect,
                                 members=2)
        else:
            m = linear_machine(plant_lin, v_case, omega, theta0, members=2)
        loop = Loop(omega, ff.t_knots_s, ff.valve_deg, target, None, rate_limit_deg_s,
                    valve.closed_deg, points[0].plant.detector_tau_s)
        run_open, run_closed = simulate(m, [loop, replace(loop, gains=table)], total)
        cases.append(CaseRun(name, scale, sig, params, run_open, run_closed,
                             rms_rel(run_open, target, end_pp, SKIP_CYCLES),
                             rms_rel(run_closed, target, end_pp, SKIP_CYCLES)))
    detail: dict[str, Any] = {}
    if chosen is not None:
        detail = chosen.detail()
    c0 = cases[0].closed_loop
    notes = (
        f"measured stroke: max - min of the beam over the last revolution, then a first-order "
        f"low-pass of {points[0].plant.detector_tau_s:.4f} s (one revolution)",
        f"controller every {h:.4f} s (half a revolution); the valve moves linearly to each "
        f"command, at most {rate_limit_deg_s:g} deg/s",
        f"loop model dead time {points[0].plant.dead_time_s:.4f} s (gauge window half a "
        "revolution + one controller interval), Pade order 2",
        "rms errors: per-revolution max - min against the target, after the first two "
        "revolutions, relative to the end stroke; top-level values: worst mismatched plant",
        "verification plant: " + ("the extended model with the saved fitted effect"
                                  if extended else "the network's linear realisation"),
    )
    return StrokeControl(
        machine=which, freq_cpm=float(freq_cpm), model="extended" if extended else "linear",
        ramp=(float(start), float(end), float(seconds)), hold_s=float(hold_s),
        reachable_pp_in=(float(lo), float(hi)), end_pp_in=float(end_pp),
        rate_limit_deg_s=float(rate_limit_deg_s),
        detector_tau_s=points[0].plant.detector_tau_s,
        dead_time_s=points[0].plant.dead_time_s, interval_s=h, points=tuple(points),
        between=tuple(between), gains=table, cases=tuple(cases),
        target_t_s=c0.cycle_t_s, target_pp_in=target(c0.cycle_t_s),
        schedule_t_s=ff.t_knots_s, schedule_valve_deg=ff.valve_deg,
        run_s=time.perf_counter() - t_start, model_detail=detail, notes=notes)
