"""The run-up program in the extended model: the fitted nonlinear equations in the time domain.

The equations of motion of :mod:`shakerctl.solvers.dynamics` (built by
:func:`shakerctl.solvers.build.build_model`, with the effect and beam damping of the scenario's
fitted model, :meth:`Scenario.fitted`, or of the diagnosis, :func:`.fitted.chosen_model`)
are driven by the crank of a speed ramp (:class:`.simulate.SpeedRamp`): at phase
``phi(t)`` and speed ``w(t)`` the crank's ``u = u(phi)``, ``u' = w du/dphi`` and
``u'' = w^2 d2u/dphi2 + w' du/dphi`` (exact; the crank's kinematics are the model's own).  The
valve coefficient follows the program at every evaluation; under ``orifice_quadratic`` the
viscous ``C`` is converted with the describing-function inverse at the valve's steady relative
velocity at that angle and speed (a table over speeds, interpolated).  From a standing start
the machine is at rest; else it is settled at the first speed and angle before ``t = 0``.

References
----------
Affeldt, H. A., Brown, G. K. & Gerrish, J. B. (1989). J. agric. Engng Res. 44 (start-up and
shut-down displacements of a trunk shaker on cherry trees).
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.schedule.envelope import LpvEnvelope, damping_and_slope
from shakerctl.analyses.schedule.extended import MAX_PREROLL_S
from shakerctl.analyses.schedule.realisation import decay_s, lpv_realisation
from shakerctl.analyses.schedule.simulate import SpeedRamp, gauge, revolution_times
from shakerctl.model.assembly import assemble
from shakerctl.model.params import Plant, ValveParams

FArray = NDArray[np.float64]
N_SPEEDS = 25  #: speeds of the quadratic damper's coefficient table


def simulate_extended_sweep(plant: Plant, valve: ValveParams, crank: SpeedRamp,
                            t_knots: FArray, theta: FArray, effect: Any,
                            rtol: float = 1e-7) -> tuple[FArray, float]:
    """The gauge's stroke per revolution (and the integration time, s) of the program
    ``theta`` at the knots ``t_knots`` in the extended model (module docstring)."""
    from scipy.integrate import solve_ivp

    from shakerctl.solvers import dynamics
    from shakerctl.solvers.build import build_model

    c0 = float(damping_and_slope(theta[0], valve)[0])
    net = plant.network
    real = lpv_realisation(net, assemble(net, plant.k))
    model = build_model([plant], np.array([c0]), effect)
    grid = np.linspace(0.0, valve.max_deg, 1801)
    c_grid = damping_and_slope(grid, valve)[0]
    w_lo, w_hi = sorted((crank.from_rad_s, crank.to_rad_s))
    speeds = np.linspace(max(w_lo, 1e-3), w_hi, N_SPEEDS)
    if getattr(model.damper, "name", "") == "orifice_quadratic":
        rows = []
        for w in speeds:
            env = LpvEnvelope(real, float(w))
            v_amp = np.abs(env.steady(c_grid) @ real.vrel_out + real.vrel_du * env.u_env[1])
            rows.append(model.damper.c2_for(c_grid, v_amp))  # type: ignore[attr-defined]
        table = np.asarray(rows, dtype=float)
    else:
        table = np.tile(c_grid, (N_SPEEDS, 1))
    d_deg = float(grid[1] - grid[0])
    h = float(t_knots[1] - t_knots[0])
    th_k = [float(v) for v in theta]
    sl_k = (np.diff(theta) / h).tolist()
    n_k, n_tab = len(sl_k), table.shape[1] - 1
    dw = float(speeds[1] - speeds[0]) if N_SPEEDS > 1 and speeds[-1] > speeds[0] else 1.0
    coeff = model.coeff
    kin, r = model.kin, model.r

    def rhs(t: float, x: FArray) -> FArray:
        if t <= 0.0:
            th, w, phi, acc = th_k[0], crank.from_rad_s, crank.from_rad_s * t, 0.0
        else:
            k = min(int(t / h), n_k - 1)
            th = th_k[k] + sl_k[k] * (t - k * h)
            w, phi, acc = float(crank.speed(t)), float(crank.phase(t)), crank.accel(t)
        pos = min(max(th / d_deg, 0.0), n_tab - 1e-9)
        i = int(pos)
        sp = min(max((w - float(speeds[0])) / dw, 0.0), N_SPEEDS - 1 - 1e-9)
        j = int(sp) if N_SPEEDS > 1 else 0
        row = table[j] + (table[min(j + 1, N_SPEEDS - 1)] - table[j]) * (sp - j)
        coeff[0] = row[i] + (row[i + 1] - row[i]) * (pos - i)
        u, du, d2u = kin.crank(np.array([phi]), r)
        we = max(w, 1e-9)
        cv = (u, du, d2u + du * acc / (we * we))
        dx, _ = dynamics.rhs(model, np.array([t]), x[:, None], np.array([we]), cv=cv)
        return np.asarray(dx[:, 0])

    t_eval = revolution_times(crank)
    t0 = time.perf_counter()
    x0 = np.zeros(model.n_states)
    if crank.from_rad_s > 0:
        period = 2.0 * math.pi / crank.from_rad_s
        t_pre = min(decay_s(real, max(c0, 1e-3), 1e-3), MAX_PREROLL_S)
        t_pre = math.ceil(t_pre / period) * period
        pre = solve_ivp(rhs, (-t_pre, 0.0), x0, rtol=rtol, atol=1e-9, method="LSODA")
        if not pre.success:
            raise RuntimeError(f"extended pre-roll failed: {pre.message}")
        x0 = pre.y[:, -1]
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), x0, t_eval=t_eval, rtol=rtol, atol=1e-9,
                    method="LSODA", max_step=0.05)
    if not sol.success:
        raise RuntimeError(f"extended simulation failed: {sol.message}")
    sim = gauge(crank, sol.t, sol.y[model.beam_x], time.perf_counter() - t0)
    return sim.pp_in, sim.seconds
