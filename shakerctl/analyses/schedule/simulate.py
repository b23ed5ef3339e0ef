"""Verification: play a valve schedule into a time-domain simulation of the machine.

The simulation integrates the network's realisation (:mod:`.realisation`, the one the
envelope model uses), ``x' = A(C(t)) x + B(C(t)) [u, u']`` with the time-varying valve
coefficient ``C(t) = damping_lb_s_in(theta(t))`` of the piecewise-linear schedule.  No state
depends on ``C``, so the realisation is exact for a moving valve: ``C'(t)`` enters nowhere.
The crank is ``u = R sin(wt)``; the machine starts in the periodic steady state of the first
valve angle.  The achieved stroke is the peak-to-peak beam displacement ``max - min`` over each
crank revolution, as the thesis's bolt-head gauge read it.  The valve law is evaluated through
:func:`shakerctl.model.valve.damping_lb_s_in`, tabulated every 0.005 deg.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15; Test Apparatus (the stroke gauge).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from shakerctl.analyses.schedule.envelope import damping_and_slope
from shakerctl.analyses.schedule.realisation import Realisation
from shakerctl.model.params import ValveParams

SAMPLES_PER_CYCLE = 128

Rhs = Callable[[float, NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class Simulation:
    """Time-domain run: per-cycle achieved stroke and the raw beam trace."""

    cycle_mid_s: NDArray[np.float64]
    pp_in: NDArray[np.float64]
    t_s: NDArray[np.float64]
    x_beam_in: NDArray[np.float64]
    seconds: float


def angle_path(t_knots: NDArray[np.float64], theta: NDArray[np.float64]
               ) -> Callable[[float], tuple[float, float]]:
    """Piecewise-linear angle through the knots: returns ``(theta(t), theta'(t))``."""
    h = float(t_knots[1] - t_knots[0])
    slope = np.diff(theta) / h
    n = theta.shape[0] - 1

    def path(t: float) -> tuple[float, float]:
        k = min(max(int(t / h), 0), n - 1)
        return float(theta[k] + slope[k] * (t - t_knots[k])), float(slope[k])

    return path


def simulate_linear(real: Realisation, valve: ValveParams, omega_rad_s: float,
                    t_knots: NDArray[np.float64], theta: NDArray[np.float64],
                    rtol: float = 1e-8) -> Simulation:
    """Simulate ``real`` with ``C(t)`` from the piecewise-linear schedule.

    Parameters
    ----------
    real
        the machine's realisation (:func:`.realisation.lpv_realisation`, or the Maxwell one).
    valve, omega_rad_s
        the valve law and the crank speed (rad/s).
    t_knots, theta
        the schedule: valve angles (deg) at the knots (equally spaced, s).
    rtol
        the integrator's relative tolerance.
    """
    r = real.crank_throw_in
    ns = real.n_states
    # x' = G0 z + p G1 z with z = [x, u, u']: one matrix product per evaluation
    g = np.block([[real.a0, real.b0], [real.a1, real.b1]])
    # the valve's parameter tabulated finely (0.005 deg), interpolated linearly
    d_deg = 0.005
    grid = np.arange(0.0, valve.max_deg + 2 * d_deg, d_deg)
    p_tab = real.parameter(damping_and_slope(grid, valve)[0]).tolist()
    n_tab = len(p_tab) - 2
    h = float(t_knots[1] - t_knots[0])
    th_k = [float(v) for v in theta]
    sl_k = (np.diff(theta) / h).tolist()
    n_k = len(sl_k)
    z = np.zeros(ns + 2)
    rw = r * omega_rad_s

    def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        k = min(max(int(t / h), 0), n_k - 1)
        th = th_k[k] + sl_k[k] * (t - k * h)
        pos = min(max(th / d_deg, 0.0), float(n_tab))
        i = int(pos)
        p = p_tab[i] + (p_tab[i + 1] - p_tab[i]) * (pos - i)
        z[:ns] = x
        z[ns] = r * math.sin(omega_rad_s * t)
        z[ns + 1] = rw * math.cos(omega_rad_s * t)
        w = g @ z
        return w[:ns] + p * w[ns:]

    c0 = damping_and_slope(theta[0], valve)[0]
    a, b = real.matrices(np.asarray(c0))
    xs = np.linalg.solve(1j * omega_rad_s * np.eye(ns) - a, b @ np.array([r, 1j * rw]))
    x0 = np.imag(xs)  # u = Im(R e^{jwt}): x(0) = Im(X)
    return run(rhs, x0, omega_rad_s, float(t_knots[-1]), out=real.out, feed_in=real.feed * r,
               rtol=rtol)


def run(rhs: Rhs, x0: NDArray[np.float64], omega_rad_s: float, t_end: float,
        out: NDArray[np.float64], feed_in: float, rtol: float = 1e-8) -> Simulation:
    """Integrate ``rhs`` (RK45) and read the peak-to-peak beam stroke of every revolution.

    The beam's displacement is ``out . x + feed_in sin(wt)`` (``feed_in``: the crank's direct
    share, in)."""
    import time

    period = 2.0 * np.pi / omega_rad_s
    n_cyc = int(np.floor(t_end / period + 1e-9))
    t_eval = np.linspace(0.0, n_cyc * period, n_cyc * SAMPLES_PER_CYCLE + 1)
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), x0, t_eval=t_eval, rtol=rtol,
                    atol=1e-10, method="RK45")
    if not sol.success:
        raise RuntimeError(f"time-domain simulation failed: {sol.message}")
    xb = out @ sol.y + feed_in * np.sin(omega_rad_s * sol.t)
    cyc = xb[: n_cyc * SAMPLES_PER_CYCLE].reshape(n_cyc, SAMPLES_PER_CYCLE)
    # close each revolution with its end sample, so a full period is seen
    ends = xb[SAMPLES_PER_CYCLE::SAMPLES_PER_CYCLE][:n_cyc, None]
    full = np.concatenate([cyc, ends], axis=1)
    pp = full.max(axis=1) - full.min(axis=1)
    mids: NDArray[np.float64] = (np.arange(n_cyc, dtype=float) + 0.5) * period
    return Simulation(mids, pp, sol.t, xb, time.perf_counter() - t0)
