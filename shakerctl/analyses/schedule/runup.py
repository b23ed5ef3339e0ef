"""`runup()`: the valve program that keeps the beam's stroke under a limit through resonance.

An engine run-up (or a coast-down) sweeps the crank speed through the beam's resonance; field
measurements on cherry trees found start-up and shut-down displacements 2 to 5 times the steady
ones (Affeldt, Brown & Gerrish (1989)).  The thesis's variable machine with K = 68 lb/in has
its beam resonance at about 90 cpm with the valve closed (the locked cylinder: the beam on its
spring, a steady stroke of about 13 in) and at about 150 cpm with it open (the slide free);
every valve angle's steady stroke passes within 1 % of 2.17 in near 150 cpm (a fixed point of
the family), and the open valve has the smallest stroke at every speed up to there.  Opening
the valve while the speed passes the resonances and closing it as the speed rises keeps the
stroke near that fixed point.

Crank.  ``w(t)`` ramps linearly (:class:`.simulate.SpeedRamp`), ``phi = integral of w dt``,
``u = R sin(phi)``, ``u' = R w cos(phi)``; the time-domain check (:func:`.simulate.simulate_sweep`)
integrates the linear realisation (:mod:`.realisation`) with ``C(t)`` and ``w(t)`` exactly.

Planning model.  The fixed-speed envelope (:mod:`.envelope`) rotates at ``e^{jwt}`` and is not
valid while ``w`` changes.  The planner uses the swept envelope instead, ``x = Im(Q e^{j phi(t)})``
with ``Q' = (A(C(t)) - j w(t) I) Q + B(C(t)) [R, j w(t) R]``: exact for any ``w(t)`` and
``C(t)`` (substitute ``z = Q e^{j phi}``; ``A``, ``B`` real), and it carries the free
vibration left by the passage through resonance as a beat of ``Q``.  It is discretised with
``C`` and ``w`` held at each step's midpoint (exact matrix exponential; steps of at most
:data:`STEP_S` and 1/16 revolution).  Since ``|Im(X e^{j phi})| <= |X|`` the gauge's reading
(``max - min`` over a revolution) is at most ``2 max |X|`` over it: the planner bounds
``2 |X|``, a conservative bound that is exact in the steady state.

Program.  The valve angle at knots :data:`KNOT_S` apart, piecewise linear, slew limited
(``|theta_{k+1} - theta_k| <= rate h``); at the operating speed the valve is at its operating
setting (a run-up ends there; a coast-down starts there).  Sequential convex programming: each
iteration linearises ``X`` in the angles and solves the second-order cone program::

    minimise   W max(s / L' - 1, 0) + mean(((theta - theta_op) / theta_c)^2) + smoothness
    subject to |X_i + J_i d| <= s / 2 (every step near the peak),  the slew limit,
               0 <= theta <= theta_c,  |d| <= Delta

(:mod:`.runup_plan`; ``L'`` the limit less ``PLAN_MARGIN`` = 1 %; an exact penalty,
``W = PENALTY``): the program closest to the operating setting that meets the limit, or, when
none does, the one with the smallest peak (``reachable`` false, ``smallest_peak_pp_in``).
Steps are accepted on the true (swept-envelope) merit, with a trust region.  The uncontrolled
run holds the valve at the operating setting throughout; both are verified in the time domain
(the linear realisation, and the extended model of :mod:`.runup_extended` when the scenario has
a fitted one, ``[fitted.MACHINE]``).

References
----------
Affeldt, H. A., Brown, G. K. & Gerrish, J. B. (1989). J. agric. Engng Res. 44 (start-up and
shut-down displacements of a trunk shaker on cherry trees).
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 10 and 14-15; Test Apparatus (the stroke gauge).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.defaults import DEFAULT_HOLD_S, DEFAULT_RATE_DEG_S
from shakerctl.analyses.schedule.envelope import damping_and_slope
from shakerctl.analyses.schedule.fitted import ChosenModel, chosen_model, planning_envelope
from shakerctl.analyses.schedule.maxwell import maxwell_effect
from shakerctl.analyses.schedule.realisation import (
    Realisation,
    configuration,
    lpv_realisation,
    valved_machine,
)
from shakerctl.analyses.schedule.runup_plan import Plan, correction, plan_program, swept_envelope
from shakerctl.analyses.schedule.simulate import (
    SpeedRamp,
    SweepSimulation,
    simulate_sweep,
    simulate_sweep_batch,
)
from shakerctl.errors import InputError
from shakerctl.model.machine import NetworkMachine
from shakerctl.model.params import ValveParams
from shakerctl.model.scenario import Scenario, load_scenario
from shakerctl.model.units import cpm_to_rad_s

FArray = NDArray[np.float64]

KNOT_S = 0.1  #: decision knots this far apart (s), more apart on long runs
MAX_KNOTS = 200
STEP_S = 0.01  #: longest swept-envelope step (s)
MAX_SECONDS = 120.0
MAX_CORRECTIONS = 3  #: re-plans against the extended model's simulated strokes


def steady_peak(real: Realisation, valve: ValveParams | None, valve_deg: float,
                cpm_lo: float, cpm_hi: float, n: int = 1201) -> tuple[float, float]:
    """The steady stroke's maximum over crank speeds in ``[cpm_lo, cpm_hi]`` at a fixed valve
    angle (the steady FRF, ``2 R |H(jw)|``) and the speed where it is (cpm)."""
    from shakerctl.analyses.schedule.envelope import LpvEnvelope

    c = 0.0 if valve is None else float(damping_and_slope(valve_deg, valve)[0])
    cpm = np.linspace(max(cpm_lo, 1e-3), cpm_hi, n)
    pp = np.array([float(LpvEnvelope(real, float(cpm_to_rad_s(f))).steady_pp_in(c))
                   for f in cpm])
    i = int(np.argmax(pp))
    return float(pp[i]), float(cpm[i])


@dataclass(frozen=True)
class Verification:
    """One model's time-domain check: the gauge's stroke per revolution of both programs."""

    model: str
    pp_in: FArray
    pp_in_uncontrolled: FArray
    simulate_s: float

    @property
    def peak_pp_in(self) -> float:
        return float(np.max(self.pp_in)) if self.pp_in.size else 0.0

    @property
    def peak_pp_in_uncontrolled(self) -> float:
        return float(np.max(self.pp_in_uncontrolled)) if self.pp_in_uncontrolled.size else 0.0


@dataclass(frozen=True)
class RunupProgram:
    """A valve program for a crank-speed ramp through the beam's resonance, verified.

    ``t_knots_s``/``valve_deg``: the program (piecewise linear); ``rev_*``: one value per crank
    revolution (its mid time and crank speed); ``linear`` (and ``extended``, with a fitted
    model) the verifications; ``constant_pp_in`` the constant machine's stroke on the same run
    (no valve: what it is).
    """

    machine: str
    from_cpm: float
    to_cpm: float
    ramp_s: float
    hold_s: float
    added_weight_lb: float
    spring_lb_in: float
    stroke_limit_in: float
    operating_valve_deg: float
    rate_limit_deg_s: float
    t_knots_s: FArray
    valve_deg: FArray
    rev_t_s: FArray
    rev_speed_cpm: FArray
    linear: Verification
    extended: Verification | None
    constant_pp_in: FArray | None
    operating_pp_in: float  #: the steady stroke at the operating speed and setting
    steady_peak_pp_in_uncontrolled: float  #: the steady FRF's maximum over the run's speeds
    steady_peak_cpm_uncontrolled: float
    predicted_peak_pp_in: float
    plan_status: str
    plan_iterations: int
    solve_s: float
    notes: tuple[str, ...] = ()
    model_detail: dict[str, Any] = field(default_factory=dict)
    plan_corrections: int = 0  #: re-plans against the extended model's simulated strokes

    @property
    def check(self) -> Verification:
        """The verification the result is judged on: the extended model's when there is one."""
        return self.extended if self.extended is not None else self.linear

    @property
    def model(self) -> str:
        return self.check.model

    @property
    def peak_stroke_pp_in(self) -> float:
        return self.check.peak_pp_in

    @property
    def peak_stroke_pp_in_uncontrolled(self) -> float:
        return self.check.peak_pp_in_uncontrolled

    @property
    def reachable(self) -> bool:
        return self.peak_stroke_pp_in <= self.stroke_limit_in

    @property
    def max_rate_deg_s(self) -> float:
        h = float(self.t_knots_s[1] - self.t_knots_s[0])
        return float(np.max(np.abs(np.diff(self.valve_deg))) / h)

    def summary(self) -> dict[str, Any]:
        """Plain JSON-ready dict."""
        def peaks(v: Verification | None) -> dict[str, float] | None:
            return None if v is None else {
                "peak_stroke_pp_in": v.peak_pp_in,
                "peak_stroke_pp_in_uncontrolled": v.peak_pp_in_uncontrolled,
                "simulate_s": v.simulate_s}

        return {
            "machine": self.machine,
            "runup": {"from_cpm": self.from_cpm, "to_cpm": self.to_cpm, "seconds": self.ramp_s,
                      "hold_s": self.hold_s},
            "added_weight_lb": self.added_weight_lb,
            "spring_lb_in": self.spring_lb_in,
            "model": self.model,
            "model_detail": dict(self.model_detail),
            "peak_stroke_pp_in": self.peak_stroke_pp_in,
            "peak_stroke_pp_in_uncontrolled": self.peak_stroke_pp_in_uncontrolled,
            "stroke_limit_in": self.stroke_limit_in,
            "reachable": self.reachable,
            "smallest_peak_pp_in": None if self.reachable else self.peak_stroke_pp_in,
            "max_rate_deg_s": self.max_rate_deg_s,
            "rate_limit_deg_s": self.rate_limit_deg_s,
            "operating_valve_deg": self.operating_valve_deg,
            "operating_stroke_pp_in": self.operating_pp_in,
            "steady_peak_pp_in_uncontrolled": self.steady_peak_pp_in_uncontrolled,
            "steady_peak_cpm_uncontrolled": self.steady_peak_cpm_uncontrolled,
            "predicted_peak_pp_in": self.predicted_peak_pp_in,
            "constant_machine_peak_pp_in": (None if self.constant_pp_in is None
                                            else float(np.max(self.constant_pp_in))),
            "linear": peaks(self.linear),
            "extended": peaks(self.extended),
            "plan_status": self.plan_status,
            "plan_iterations": self.plan_iterations,
            "plan_corrections": self.plan_corrections,
            "solve_s": self.solve_s,
            "program": {"t_s": self.t_knots_s.tolist(), "valve_deg": self.valve_deg.tolist()},
            "revolutions": {"t_s": self.rev_t_s.tolist(), "speed_cpm": self.rev_speed_cpm.tolist(),
                            "stroke_pp_in": self.check.pp_in.tolist(),
                            "stroke_pp_in_uncontrolled": self.check.pp_in_uncontrolled.tolist()},
            "notes": list(self.notes),
        }

    def csv_text(self) -> str:
        """One row per crank revolution."""
        cols = ["t_s", "speed_cpm", "valve_deg", "stroke_pp_in", "stroke_pp_in_uncontrolled"]
        data = [self.rev_t_s, self.rev_speed_cpm,
                np.interp(self.rev_t_s, self.t_knots_s, self.valve_deg),
                self.check.pp_in, self.check.pp_in_uncontrolled]
        if self.constant_pp_in is not None:
            cols.append("constant_machine_pp_in")
            data.append(self.constant_pp_in)
        lines = [",".join(cols)] + [",".join(f"{float(v):.6g}" for v in row)
                                    for row in zip(*data, strict=True)]
        return "\n".join(lines) + "\n"

    def plot(self) -> Any:
        from shakerctl.analyses.schedule.runup_plot import runup_figure

        return runup_figure(self)


def _validate(speeds: tuple[float, float, float], limit: float, hold_s: float,
              rate: float, weight: float) -> None:
    a, b, seconds = speeds
    if not all(np.isfinite(v) for v in (a, b, seconds)):
        raise InputError(f"--runup: values must be finite, got {speeds!r}")
    if a < 0 or b < 0:
        raise InputError(f"--runup: crank speeds must be zero or positive (cpm), got {speeds!r}")
    if a == b:
        raise InputError(f"--runup: FROM and TO must differ (a run-up or a coast-down), got "
                         f"{a:g} cpm twice")
    if not seconds > 0:
        raise InputError(f"--runup: the ramp time must be positive, got {seconds!r} s")
    if seconds + hold_s > MAX_SECONDS:
        raise InputError(f"--runup/--hold: {seconds + hold_s:g} s is too long (at most "
                         f"{MAX_SECONDS:g} s)")
    if not (np.isfinite(limit) and limit > 0):
        raise InputError(f"--stroke-limit: must be positive (peak-to-peak, in), got {limit!r}")
    if not hold_s >= 0:
        raise InputError(f"--hold: must be zero or positive, got {hold_s!r} s")
    if not rate > 0:
        raise InputError(f"--max-rate: must be positive, got {rate!r} deg/s")
    if not weight >= 0:
        raise InputError(f"--weight: must be zero or positive, got {weight!r} lb")


def runup(speeds: tuple[float, float, float], stroke_limit_in: float, *,
          valve_deg: float | None = None, added_weight_lb: float = 0.0,
          spring_lb_in: float | None = None, hold_s: float = DEFAULT_HOLD_S,
          max_rate_deg_s: float = DEFAULT_RATE_DEG_S, model: str = "auto",
          scenario: Scenario | None = None, machine: str | None = None,
          solver: str = "CLARABEL") -> RunupProgram:
    """Valve program for the crank-speed ramp ``(from_cpm, to_cpm, seconds)``.

    Parameters
    ----------
    speeds
        Crank speeds at the start and the end (cpm) and the ramp time (s): a run-up
        (``from < to``; the valve reaches ``valve_deg`` when the speed reaches ``to``) or a
        coast-down (``from > to``; the valve starts at ``valve_deg``).
    stroke_limit_in
        The largest acceptable beam stroke (peak-to-peak over a revolution, in).
    valve_deg
        The operating setting (deg; default the closed valve, the machine's largest stroke);
        the uncontrolled run holds it throughout.
    added_weight_lb, spring_lb_in
        The configuration (spring: the scenario's first, 68 lb/in for the thesis's machine).
    hold_s
        Time at the end speed after the ramp (the passage's free vibration rings out there).
    max_rate_deg_s
        Valve slew limit (default :data:`DEFAULT_RATE_DEG_S`, 30 deg/s: a small electric
        quarter-turn actuator, 90 deg in 3 s).
    model
        ``auto``: verify in the linear realisation, and in the extended model too when the
        scenario has a fitted one (``[fitted.MACHINE]``); ``linear``; ``extended`` (the fitted
        model, or the one ``shakerctl diagnose`` chooses; the thesis's machines).
    machine
        The machine whose valve is programmed (:func:`.realisation.valved_machine`).

    Returns
    -------
    RunupProgram
        the valve program, the simulated peak stroke with it and with the valve held.

    Examples
    --------
    A 5 s run-up of the thesis's variable machine to 408 cpm under a 2.5 in stroke limit,
    on the linear model: the valve held closed passes the beam's resonance at 5.2 in, the
    program keeps it under the limit:

    >>> import shakerctl as sk
    >>> s = sk.runup((0.0, 408.0, 5.0), 2.5, model="linear").summary()
    >>> round(s["peak_stroke_pp_in_uncontrolled"], 1), s["peak_stroke_pp_in"] < 2.5
    (5.2, True)

    References
    ----------
    Affeldt, Brown & Gerrish (1989); Kramer (1967), Eq. 14-15.
    """
    _validate(speeds, stroke_limit_in, hold_s, max_rate_deg_s, added_weight_lb)
    if model not in ("auto", "linear", "extended"):
        raise InputError(f"--model: must be auto, linear or extended, got {model!r}")
    sc = scenario if scenario is not None else load_scenario()
    which = valved_machine(sc, machine)
    mach = sc.machine(which)
    valve = mach.valve
    assert valve is not None
    op = float(valve.closed_deg if valve_deg is None else valve_deg)
    if not 0.0 <= op <= valve.max_deg:
        raise InputError(f"--valve: must be within 0 to {valve.max_deg:g} deg, got {op!r}")
    op = min(op, float(valve.closed_deg))  # past closure the damping does not change
    spring = float(spring_lb_in) if spring_lb_in is not None else sc.grid(which).spring_lb_in[0]
    net, asm = configuration(mach, spring, added_weight_lb)
    real = lpv_realisation(net, asm)
    chosen: ChosenModel | None = None
    if model == "extended" or (model == "auto" and sc.fitted(which) is not None):
        chosen = chosen_model(sc, which)
    plan_valve = valve if chosen is None or chosen.valve is None else chosen.valve
    plan_real = real if chosen is None else planning_envelope(
        mach, spring, added_weight_lb, 1.0, chosen)[2].real
    f0, f1, seconds = (float(v) for v in speeds)
    crank = SpeedRamp(float(cpm_to_rad_s(f0)), float(cpm_to_rad_s(f1)), seconds, float(hold_s))
    total = crank.total_s
    n = max(int(np.ceil(total / KNOT_S - 1e-9)), 2)
    n = min(n, MAX_KNOTS - 1)
    h = total / n
    t = np.arange(n + 1, dtype=float) * h
    w_max = max(crank.from_rad_s, crank.to_rad_s)
    substeps = int(np.ceil(h / min(STEP_S, 2.0 * np.pi / w_max / 16.0) - 1e-9))
    fixed = t >= seconds - 1e-9 if f1 > f0 else np.arange(n + 1) == 0
    t0 = time.perf_counter()
    plan = plan_program(plan_real, plan_valve, crank, h, n + 1, substeps, stroke_limit_in,
                        max_rate_deg_s, op, fixed, solver=solver)
    solve_s = time.perf_counter() - t0
    unc = np.full(n + 1, op)
    extended: Verification | None = None
    detail: dict[str, Any] = {}
    corrections = 0
    if chosen is not None:
        plan, extended, corrections = _corrected(plan, chosen, mach, spring, added_weight_lb,
                                                 plan_real, plan_valve, crank, t, substeps,
                                                 stroke_limit_in, max_rate_deg_s, op, fixed,
                                                 solver)
        solve_s = time.perf_counter() - t0 - extended.simulate_s
        detail = chosen.detail()
    ctrl, free = simulate_sweep_batch(real, valve, crank, t, [plan.theta, unc])
    linear = Verification("linear", ctrl.pp_in, free.pp_in, ctrl.seconds)
    notes = [f"planned on the swept envelope ({n + 1} knots {h:.3f} s apart, {substeps} steps "
             "each; the planner bounds 2|X|, at least the gauge's reading)",
             "verified: max - min of the beam displacement over each crank revolution",
             f"start: {'at rest' if f0 == 0 else f'the periodic steady state at {f0:g} cpm'}"]
    if chosen is not None:
        notes.append(
            f"verified open loop in the extended model ({detail['effect']}); planned on the "
            "swept envelope of its network with the effects' elements" + (
                ", fluid compliance as a Maxwell element" if maxwell_effect(chosen.effect)
                else "") + f", its bound corrected {corrections} time(s) by the extended "
            "model's simulated stroke per revolution (the envelope's bound times their ratio)")
        if chosen.valve is not None:
            notes.append("valve law refitted to the fit's per-angle coefficients (closed at "
                         f"{chosen.valve.closed_deg:.1f} deg); the linear check keeps the "
                         "scenario's")
    const_pp = _constant_machine(sc, spring, added_weight_lb, crank, t)
    env_op = steady_peak(real, valve, op, f1, f1, n=1)[0]
    sp, sp_cpm = steady_peak(real, valve, op, min(f0, f1), max(f0, f1))
    return RunupProgram(
        machine=which, from_cpm=f0, to_cpm=f1, ramp_s=seconds, hold_s=float(hold_s),
        added_weight_lb=float(added_weight_lb), spring_lb_in=spring,
        stroke_limit_in=float(stroke_limit_in), operating_valve_deg=op,
        rate_limit_deg_s=float(max_rate_deg_s), t_knots_s=t, valve_deg=plan.theta,
        rev_t_s=ctrl.rev_mid_s, rev_speed_cpm=ctrl.rev_speed_rad_s * 60.0 / (2.0 * np.pi),
        linear=linear, extended=extended, constant_pp_in=const_pp, operating_pp_in=env_op,
        steady_peak_pp_in_uncontrolled=sp, steady_peak_cpm_uncontrolled=sp_cpm,
        predicted_peak_pp_in=plan.predicted_peak_pp_in, plan_status=plan.status,
        plan_iterations=plan.iterations, solve_s=solve_s, notes=tuple(notes),
        model_detail=detail, plan_corrections=corrections)


def _corrected(plan: Plan, chosen: ChosenModel, mach: NetworkMachine, spring: float,
               weight: float, real: Realisation, valve: ValveParams, crank: SpeedRamp,
               t: FArray, substeps: int, limit: float, rate: float, op: float,
               fixed: NDArray[np.bool_], solver: str) -> tuple[Plan, Verification, int]:
    """Verify ``plan`` in the extended model and, while its peak exceeds the limit, plan again
    with the envelope's bound scaled per revolution by the extended stroke over the bound
    (:func:`.runup_plan.correction`), at most :data:`MAX_CORRECTIONS` times; the program with
    the smallest extended peak is kept.  Returns it, its verification (with the valve held at
    the operating setting) and the number of corrections made."""
    from shakerctl.analyses.schedule.runup_extended import simulate_extended_sweep

    plant = mach.with_beam_damping_ratio(chosen.beam_damping_ratio).plant(spring, weight)
    h = float(t[1] - t[0])
    rev_mid = crank.time_at_phase((np.arange(crank.revolutions(), dtype=float) + 0.5)
                                  * 2.0 * np.pi)
    pp, sim_s = simulate_extended_sweep(plant, valve, crank, t, plan.theta, chosen.effect)
    best, best_pp, made = plan, pp, 0
    # an envelope that carries the model exactly needs no correction; nor does a plan whose
    # own envelope cannot meet the limit
    while (not chosen.enveloped and float(np.max(pp)) > limit and made < MAX_CORRECTIONS
           and plan.predicted_peak_pp_in <= limit):
        raw = swept_envelope(real, valve, crank, h, plan.theta, substeps)
        w = correction(raw, crank, pp, rev_mid)
        plan = plan_program(real, valve, crank, h, t.size, substeps, limit, rate, op, fixed,
                            solver=solver, weight=w, start=plan.theta)
        pp, s = simulate_extended_sweep(plant, valve, crank, t, plan.theta, chosen.effect)
        sim_s += s
        made += 1
        if float(np.max(pp)) < float(np.max(best_pp)):
            best, best_pp = plan, pp
    free, s = simulate_extended_sweep(plant, valve, crank, t, np.full(t.size, op),
                                      chosen.effect)
    return best, Verification("extended", best_pp, free, sim_s + s), made


def _constant_machine(sc: Scenario, spring: float, weight: float, crank: SpeedRamp,
                      t: FArray) -> FArray | None:
    """The thesis's constant machine on the same run (no valve), when the scenario has it."""
    if "constant" not in sc.machine_names or sc.machine("constant").has_valve:
        return None
    real = lpv_realisation(*configuration(sc.machine("constant"), spring, weight))
    return simulate_sweep(real, None, crank, t, np.zeros_like(t)).pp_in


def constant_simulation(sc: Scenario, spring: float, weight: float,
                        crank: SpeedRamp) -> SweepSimulation:
    """The constant machine's run (for checks and figures)."""
    real = lpv_realisation(*configuration(sc.machine("constant"), spring, weight))
    t = np.array([0.0, crank.total_s])
    return simulate_sweep(real, None, crank, t, np.zeros(2))
