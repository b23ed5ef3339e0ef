"""Verification: play a valve schedule into a time-domain simulation of the shared model.

The simulation is the shared state space (:func:`shakerctl.model.linear.statespace`, states
``[z, x3, y]``) with a time-varying damping ``C(t) = damping_lb_s_in(theta(t))``: its matrices
are affine in ``C`` (``A = A0 + C A1``, ``B = C B1``, read off the shared model at two values of
``C`` and checked at a third).  That realisation is exact for a constant ``C``; for a moving
valve, Kramer (1967) Eq. 14-15 with ``C(t)`` add two terms, since ``y`` contains ``C`` and the
conserved drift ``D = z' + C (x2 - x3)`` is no longer conserved::

    y' = -K x3 - C'(t) (x2 - x3),      D' = C'(t) (x2 - x3),      z' = -C (x2 - x3) + D

(``D = 0`` and ``C' = 0`` give the shared model back).  The crank is ``u = R sin(wt)``; the
machine starts in the periodic steady state of the first valve angle.  The achieved stroke is
the peak-to-peak beam displacement ``max - min`` over each crank revolution, as the thesis's
bolt-head gauge read it.  The valve law is evaluated through
:func:`shakerctl.model.valve.damping_lb_s_in`, tabulated every 0.005 deg with its slope.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from shakerctl.analysis.schedule.envelope import damping_and_slope
from shakerctl.model import linear
from shakerctl.model.params import Plant, ValveParams

SAMPLES_PER_CYCLE = 128

Rhs = Callable[[float, NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class LpvShared:
    """The shared state space as a linear parameter-varying system in ``C``."""

    a0: NDArray[np.float64]
    a1: NDArray[np.float64]
    b1: NDArray[np.float64]
    m1: float
    mt: float

    @classmethod
    def of(cls, plant: Plant) -> LpvShared:
        s0 = linear.statespace(plant, 0.0)
        s1 = linear.statespace(plant, 1.0)
        a0, a1 = np.asarray(s0.A), np.asarray(s1.A) - np.asarray(s0.A)
        b1 = (np.asarray(s1.B) - np.asarray(s0.B))[:, 0]
        s3 = linear.statespace(plant, 3.7)
        if not (np.allclose(s3.A, a0 + 3.7 * a1) and np.allclose(np.asarray(s3.B)[:, 0],
                                                                  3.7 * b1)
                and np.allclose(s0.B, 0.0)):
            raise ValueError("the shared state space is not affine in the damping")
        return cls(a0, a1, b1, plant.m1, plant.m1 + plant.m2)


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


def simulate_linear(plant: Plant, valve: ValveParams, omega_rad_s: float,
                    t_knots: NDArray[np.float64], theta: NDArray[np.float64],
                    rtol: float = 1e-8) -> Simulation:
    """Simulate the shared model with ``C(t)`` from the piecewise-linear schedule."""
    lpv = LpvShared.of(plant)
    r = plant.crank_throw_in
    a0, a1, b1, m1, mt = lpv.a0, lpv.a1, lpv.b1, lpv.m1, lpv.mt
    # the valve law and its slope tabulated finely (0.005 deg), both interpolated linearly (a
    # continuous slope keeps the integrator's steps long)
    d_deg = 0.005
    grid = np.arange(0.0, valve.max_deg + 2 * d_deg, d_deg)
    c_arr, dc_arr = damping_and_slope(grid, valve)
    c_tab, dc_tab = c_arr.tolist(), dc_arr.tolist()
    n_tab = len(c_tab) - 2
    h = float(t_knots[1] - t_knots[0])
    th_k = [float(v) for v in theta]
    sl_k = (np.diff(theta) / h).tolist()
    n_k = len(sl_k)
    a0l, a1l, b1l = a0.tolist(), a1.tolist(), b1.tolist()

    def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        k = min(max(int(t / h), 0), n_k - 1)
        thdot = sl_k[k]
        th = th_k[k] + thdot * (t - k * h)
        pos = min(max(th / d_deg, 0.0), float(n_tab))
        i = int(pos)
        f = pos - i
        c = c_tab[i] + (c_tab[i + 1] - c_tab[i]) * f
        cdot = (dc_tab[i] + (dc_tab[i + 1] - dc_tab[i]) * f) * thdot
        u = r * math.sin(omega_rad_s * t)
        x0, x1, x2, x3 = float(x[0]), float(x[1]), float(x[2]), float(x[3])
        rel = (x0 + m1 * u) / mt - x1
        out = np.empty(4)
        for row in range(3):
            p0, p1 = a0l[row], a1l[row]
            out[row] = ((p0[0] + c * p1[0]) * x0 + (p0[1] + c * p1[1]) * x1
                        + (p0[2] + c * p1[2]) * x2 + c * b1l[row] * u)
        out[0] += x3
        out[2] -= cdot * rel
        out[3] = cdot * rel
        return out

    c0 = float(damping_and_slope(theta[0], valve)[0])
    a = a0 + c0 * a1
    xs = np.linalg.solve(1j * omega_rad_s * np.eye(3) - a, c0 * b1 * r)
    x0 = np.r_[np.imag(xs), 0.0]  # u = Im(R e^{jwt}): x(0) = Im(X)
    return run(rhs, x0, omega_rad_s, float(t_knots[-1]), beam_index=1, rtol=rtol)


def run(rhs: Rhs, x0: NDArray[np.float64], omega_rad_s: float, t_end: float,
        beam_index: int, rtol: float = 1e-8) -> Simulation:
    """Integrate ``rhs`` (RK45) and read the peak-to-peak beam stroke of every revolution."""
    import time

    period = 2.0 * np.pi / omega_rad_s
    n_cyc = int(np.floor(t_end / period + 1e-9))
    t_eval = np.linspace(0.0, n_cyc * period, n_cyc * SAMPLES_PER_CYCLE + 1)
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), x0, t_eval=t_eval, rtol=rtol,
                    atol=1e-10, method="RK45")
    if not sol.success:
        raise RuntimeError(f"time-domain simulation failed: {sol.message}")
    xb = sol.y[beam_index]
    cyc = xb[: n_cyc * SAMPLES_PER_CYCLE].reshape(n_cyc, SAMPLES_PER_CYCLE)
    # close each revolution with its end sample, so a full period is seen
    ends = xb[SAMPLES_PER_CYCLE::SAMPLES_PER_CYCLE][:n_cyc, None]
    full = np.concatenate([cyc, ends], axis=1)
    pp = full.max(axis=1) - full.min(axis=1)
    mids: NDArray[np.float64] = (np.arange(n_cyc, dtype=float) + 0.5) * period
    return Simulation(mids, pp, sol.t, xb, time.perf_counter() - t0)
