"""Verification in the extended model (``--model extended``): the schedule played open loop.

The schedule is planned on the network's envelope model, or, for a fluid compliance (the Maxwell
element, a linear effect), on its Maxwell envelope (:mod:`.maxwell`); here it is played into the
equations of motion of :mod:`shakerctl.solvers.dynamics` with an effect of the catalogue (the
one ``shakerctl diagnose`` chose for the scenario's measured data -- read from the scenario's
``[fitted.MACHINE]`` table when ``diagnose --save`` wrote one, else by running the diagnosis --
or one given explicitly),
an independent check that shows what any model mismatch costs.  Those equations use velocity-level
states (no state contains the damper coefficient), so a time-varying coefficient is exact: the
coefficient of the one-point batch model is updated at every evaluation.

Angle -> damper coefficient: the valve law (:func:`shakerctl.model.valve.damping_lb_s_in`);
under ``orifice_quadratic`` (force ``c2 v|v|``) the viscous ``C`` is converted with the
describing-function inverse ``c2 = 3 pi C / (8 V)`` (:meth:`OrificeQuadratic.c2_for`) at the
relative-velocity amplitude ``V`` across the valve dashpot in the network's steady state at
that angle (:mod:`.realisation`).  The machine is settled at the first angle before ``t = 0``
(pre-roll from rest over the time its slowest mode takes to decay by 1e-3, at most
:data:`MAX_PREROLL_S`).  Those equations take the thesis's machines (a
:class:`~shakerctl.model.params.Plant`).

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.schedule.envelope import LpvEnvelope, damping_and_slope
from shakerctl.analyses.schedule.realisation import decay_s, lpv_realisation
from shakerctl.analyses.schedule.simulate import SAMPLES_PER_CYCLE, Simulation
from shakerctl.errors import InputError
from shakerctl.model.assembly import assemble
from shakerctl.model.params import Plant, ValveParams
from shakerctl.model.scenario import Scenario

MAX_PREROLL_S = 6.0


def chosen_effect(scenario: Scenario, machine: str) -> tuple[Any, float, str]:
    """The extended model ``diagnose`` chooses for the scenario's measured data of ``machine``.

    The scenario's saved fit (``[fitted.MACHINE]``, :meth:`Scenario.fitted`) when it has one:
    no diagnosis is run (a warning when the scenario's measured file is not the one fitted).
    Without one, the diagnosis of the scenario's measured data is run (about 15-30 s).

    Returns ``(effect or None, beam_damping_ratio, name)``; raises :class:`InputError` when the
    diagnosis is not available or fails.
    """
    fm = scenario.fitted(machine)
    if fm is not None:
        _check_source(scenario, fm.source.sha256)
        name = (fm.model if fm.is_extended or fm.model == "none"
                else f"{fm.model} (reading only; dynamics unchanged)")
        return fm.effect, fm.beam_damping_ratio, name
    path = scenario.data.get("measured")
    if path is None:
        raise InputError("--model extended: the scenario names no measured data "
                         "(data.measured) to diagnose", path=str(scenario.source))
    try:
        from shakerctl.analyses.diagnose import diagnose
        from shakerctl.analyses.diagnose.candidates import catalogue
        from shakerctl.effects import EFFECTS

        md = diagnose(path, scenario, cv=False)[machine]
        chosen = md.chosen
        cand = next((c for c in catalogue(machine, scenario.machine(machine).has_valve)
                     if c.name == md.best_effect), None)
        if cand is not None and cand.effect is not None:
            # the physical effect of the chosen model (an "effect+sensor_gain" combination's
            # gain scales the recorded accelerations only)
            names = {p.name for p in EFFECTS[cand.effect].parameters}
            effect = EFFECTS[cand.effect].from_params(
                {k: v for k, v in chosen.params.items() if k in names})
            return effect, float(md.beam_damping_ratio), str(md.best_effect)
        # "none", or a reading-only candidate (sensor_gain scales recorded accelerations and
        # leaves the dynamics alone): the extended dynamics are the baseline's, with the
        # diagnosed structural beam damping
        name = ("none" if md.best_effect == "none"
                else f"{md.best_effect} (reading only; dynamics unchanged)")
        return None, float(md.beam_damping_ratio), name
    except InputError:
        raise
    except Exception as exc:  # the diagnosis is another module's work in progress
        raise InputError(
            "--model extended: the extended model chosen by `shakerctl diagnose` is not "
            f"available ({type(exc).__name__}: {exc}); use --model linear") from None


def _check_source(scenario: Scenario, sha256: str) -> None:
    """Warn when the scenario's measured data file is not the one the saved fit came from."""
    import hashlib

    from shakerctl.errors import warn_input

    path = scenario.data.get("measured")
    if path is None:
        return
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return
    if digest != sha256:
        warn_input("the saved fitted model came from another data file than data.measured "
                   "(SHA-256 differs); using the saved fit", path=str(scenario.source),
                   key="fitted")


def simulate_extended(plant: Plant, valve: ValveParams, omega_rad_s: float,
                      t_knots: NDArray[np.float64], theta: NDArray[np.float64],
                      effect: Any, rtol: float = 1e-7) -> Simulation:
    """Play the piecewise-linear schedule into the extended equations of motion."""
    import time

    from scipy.integrate import solve_ivp

    from shakerctl.solvers import dynamics
    from shakerctl.solvers.build import build_model

    c0 = float(damping_and_slope(theta[0], valve)[0])
    net = plant.network
    real = lpv_realisation(net, assemble(net, plant.k))
    model = build_model([plant], np.array([c0]), effect)
    quadratic = getattr(model.damper, "name", "") == "orifice_quadratic"
    grid = np.linspace(0.0, valve.max_deg, 9001)
    c_grid = damping_and_slope(grid, valve)[0]
    if quadratic:
        env = LpvEnvelope(real, omega_rad_s)
        q = env.steady(c_grid)
        v_amp = np.abs(q @ real.vrel_out + real.vrel_du * env.u_env[1])
        c_grid = np.asarray(model.damper.c2_for(c_grid, v_amp))  # type: ignore[attr-defined]
    coeff_tab = c_grid.tolist()
    d_deg = float(grid[1] - grid[0])
    h = float(t_knots[1] - t_knots[0])
    th_k = [float(v) for v in theta]
    sl_k = (np.diff(theta) / h).tolist()
    n_k = len(sl_k)
    n_tab = len(coeff_tab) - 1
    om = np.array([omega_rad_s])
    coeff = model.coeff  # the batch's (1,) array, updated in place

    def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        if t <= 0.0:
            th = th_k[0]
        else:
            k = min(int(t / h), n_k - 1)
            th = th_k[k] + sl_k[k] * (t - k * h)
        pos = min(max(th / d_deg, 0.0), n_tab - 1e-9)
        i = int(pos)
        coeff[0] = coeff_tab[i] + (coeff_tab[i + 1] - coeff_tab[i]) * (pos - i)
        dx, _ = dynamics.rhs(model, np.array([t]), x[:, None], om)
        return np.asarray(dx[:, 0])

    t_pre = min(decay_s(real, max(c0, 1e-3), 1e-3), MAX_PREROLL_S)
    period = 2.0 * math.pi / omega_rad_s
    t_pre = math.ceil(t_pre / period) * period
    n_cyc = int(np.floor(float(t_knots[-1]) / period + 1e-9))
    t_eval = np.linspace(0.0, n_cyc * period, n_cyc * SAMPLES_PER_CYCLE + 1)
    t0 = time.perf_counter()
    x0 = np.zeros(model.n_states)
    pre = solve_ivp(rhs, (-t_pre, 0.0), x0, rtol=rtol, atol=1e-9, method="LSODA")
    if not pre.success:
        raise RuntimeError(f"extended pre-roll failed: {pre.message}")
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), pre.y[:, -1], t_eval=t_eval, rtol=rtol,
                    atol=1e-9, method="LSODA")
    if not sol.success:
        raise RuntimeError(f"extended simulation failed: {sol.message}")
    xb = sol.y[model.beam_x]
    cyc = xb[: n_cyc * SAMPLES_PER_CYCLE].reshape(n_cyc, SAMPLES_PER_CYCLE)
    ends = xb[SAMPLES_PER_CYCLE::SAMPLES_PER_CYCLE][:n_cyc, None]
    full = np.concatenate([cyc, ends], axis=1)
    pp = full.max(axis=1) - full.min(axis=1)
    mids: NDArray[np.float64] = (np.arange(n_cyc, dtype=float) + 0.5) * period
    return Simulation(mids, pp, sol.t, xb, time.perf_counter() - t0)
