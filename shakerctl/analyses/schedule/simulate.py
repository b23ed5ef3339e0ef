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


def valve_program(real: Realisation, valve: ValveParams | None, t_knots: NDArray[np.float64],
                  theta: NDArray[np.float64]) -> Callable[[float], float]:
    """The realisation's valve parameter at time ``t`` for the piecewise-linear valve angle
    ``theta`` at the knots ``t_knots``: the valve law tabulated every 0.005 deg and
    interpolated linearly (no valve: 0)."""
    if valve is None:
        p_tab, d_deg = [0.0, 0.0, 0.0], 1.0
    else:
        d_deg = 0.005
        grid = np.arange(0.0, valve.max_deg + 2 * d_deg, d_deg)
        p_tab = real.parameter(damping_and_slope(grid, valve)[0]).tolist()
    n_tab = float(len(p_tab) - 2)
    h = float(t_knots[1] - t_knots[0])
    th_k = [float(v) for v in theta]
    sl_k = (np.diff(theta) / h).tolist()
    n_k = len(sl_k)

    def parameter_at(t: float) -> float:
        k = min(max(int(t / h), 0), n_k - 1)
        pos = min(max((th_k[k] + sl_k[k] * (t - k * h)) / d_deg, 0.0), n_tab)
        i = int(pos)
        return float(p_tab[i] + (p_tab[i + 1] - p_tab[i]) * (pos - i))

    return parameter_at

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
    parameter_at = valve_program(real, valve, t_knots, theta)
    z = np.zeros(ns + 2)
    rw = r * omega_rad_s

    def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        p = parameter_at(t)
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


@dataclass(frozen=True)
class SpeedRamp:
    """A crank whose speed changes linearly: ``w(t) = w0 + alpha t`` for ``0 <= t <= ramp_s``,
    then held at ``w1`` for ``hold_s``.

    The crank phase is ``phi(t) = integral of w dt`` (``phi(0) = 0``), so ``u = R sin(phi)`` and
    ``u' = R w cos(phi)``.  ``w0 < w1`` is an engine run-up, ``w0 > w1`` a coast-down and
    ``w0 = w1`` a constant speed.  Speeds are rad/s and zero or positive.

    References
    ----------
    Affeldt, H. A., Brown, G. K. & Gerrish, J. B. (1989). J. agric. Engng Res. 44 (start-up
    and shut-down displacements of a trunk shaker on cherry trees, 2-5 times the steady ones).
    """

    from_rad_s: float
    to_rad_s: float
    ramp_s: float
    hold_s: float = 0.0

    @property
    def total_s(self) -> float:
        return self.ramp_s + self.hold_s

    @property
    def alpha_rad_s2(self) -> float:
        return (self.to_rad_s - self.from_rad_s) / self.ramp_s if self.ramp_s > 0 else 0.0

    def speed(self, t: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """``w(t)``, rad/s."""
        tc = np.clip(np.asarray(t, dtype=float), 0.0, self.ramp_s)
        return np.asarray(self.from_rad_s + self.alpha_rad_s2 * tc)

    def accel(self, t: float) -> float:
        """``w'(t)``, rad/s^2."""
        return self.alpha_rad_s2 if 0.0 <= t < self.ramp_s else 0.0

    def phase(self, t: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """``phi(t)``, rad."""
        tt = np.asarray(t, dtype=float)
        tc = np.clip(tt, 0.0, self.ramp_s)
        ramp = self.from_rad_s * tc + 0.5 * self.alpha_rad_s2 * tc**2
        return np.asarray(ramp + self.to_rad_s * np.maximum(tt - self.ramp_s, 0.0))

    def time_at_phase(self, phi: NDArray[np.float64]) -> NDArray[np.float64]:
        """The inverse of :meth:`phase` (phases the crank reaches; ``w > 0`` there)."""
        p = np.asarray(phi, dtype=float)
        p_ramp = float(self.phase(self.ramp_s))
        w0, a = self.from_rad_s, self.alpha_rad_s2
        if abs(a) * self.ramp_s <= 1e-12 * max(w0, 1e-300):
            t_ramp = p / max(w0, 1e-300)
        else:
            pr = np.minimum(p, p_ramp)
            den = w0 + np.sqrt(np.maximum(w0 * w0 + 2.0 * a * pr, 0.0))
            t_ramp = np.divide(2.0 * pr, den, out=np.zeros_like(pr), where=den > 0)  # stable
        t_hold = (p - p_ramp) / max(self.to_rad_s, 1e-300)
        return np.asarray(np.where(p <= p_ramp, t_ramp, self.ramp_s + t_hold))

    def revolutions(self) -> int:
        """Whole crank revolutions completed in :attr:`total_s`."""
        return int(np.floor(float(self.phase(self.total_s)) / (2.0 * np.pi) + 1e-9))


@dataclass(frozen=True)
class SweepSimulation:
    """A run with a time-varying crank speed: per revolution the gauge's stroke, its mid time
    and the crank speed then, and the raw beam trace (sampled uniformly in crank phase)."""

    rev_mid_s: NDArray[np.float64]
    rev_speed_rad_s: NDArray[np.float64]
    pp_in: NDArray[np.float64]
    t_s: NDArray[np.float64]
    x_beam_in: NDArray[np.float64]
    seconds: float


def revolution_times(crank: SpeedRamp) -> NDArray[np.float64]:
    """Sample times: :data:`SAMPLES_PER_CYCLE` per crank revolution, uniform in phase."""
    n_rev = crank.revolutions()
    phi = np.linspace(0.0, 2.0 * np.pi * n_rev, n_rev * SAMPLES_PER_CYCLE + 1)
    return crank.time_at_phase(phi)


def gauge(crank: SpeedRamp, t_s: NDArray[np.float64], x_beam_in: NDArray[np.float64],
          seconds: float) -> SweepSimulation:
    """The gauge's reading, ``max - min`` over each revolution, of a trace sampled at
    :func:`revolution_times`."""
    n_rev = (t_s.shape[0] - 1) // SAMPLES_PER_CYCLE
    cyc = x_beam_in[: n_rev * SAMPLES_PER_CYCLE].reshape(n_rev, SAMPLES_PER_CYCLE)
    ends = x_beam_in[SAMPLES_PER_CYCLE::SAMPLES_PER_CYCLE][:n_rev, None]
    full = np.concatenate([cyc, ends], axis=1)
    mid_phi = (np.arange(n_rev, dtype=float) + 0.5) * 2.0 * np.pi
    mids = crank.time_at_phase(mid_phi)
    return SweepSimulation(mids, crank.speed(mids), full.max(axis=1) - full.min(axis=1),
                           t_s, x_beam_in, seconds)


def steady_start(real: Realisation, damping_lb_s_in: float, omega_rad_s: float
                 ) -> NDArray[np.float64]:
    """The periodic steady state at phase 0 (``u = Im(R e^{j phi})``); rest at ``w = 0``."""
    r = real.crank_throw_in
    a, b = real.matrices(np.asarray(damping_lb_s_in))
    xs = np.linalg.solve(1j * omega_rad_s * np.eye(real.n_states) - a,
                         b @ np.array([r, 1j * omega_rad_s * r]))
    return np.asarray(np.imag(xs))


def simulate_sweep(real: Realisation, valve: ValveParams | None, crank: SpeedRamp,
                   t_knots: NDArray[np.float64], theta: NDArray[np.float64],
                   rtol: float = 1e-8) -> SweepSimulation:
    """Simulate ``real`` with the crank ``crank`` and ``C(t)`` from the piecewise-linear
    schedule (exact equations: ``u = R sin(phi(t))``, ``u' = R w(t) cos(phi(t))``).

    The machine starts in the periodic steady state of the first angle at the first speed
    (at rest from ``w = 0``).  ``valve`` None: a machine without a valve (``theta`` unused).
    """
    import time

    r = real.crank_throw_in
    ns = real.n_states
    g = np.block([[real.a0, real.b0], [real.a1, real.b1]])
    parameter_at = valve_program(real, valve, t_knots, theta)
    z = np.zeros(ns + 2)
    w0, alpha, t_r, w1 = crank.from_rad_s, crank.alpha_rad_s2, crank.ramp_s, crank.to_rad_s

    def rhs(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        p = parameter_at(t)
        if t < t_r:
            w, phi = w0 + alpha * t, w0 * t + 0.5 * alpha * t * t
        else:
            w, phi = w1, w0 * t_r + 0.5 * alpha * t_r * t_r + w1 * (t - t_r)
        z[:ns] = x
        z[ns] = r * math.sin(phi)
        z[ns + 1] = r * w * math.cos(phi)
        out = g @ z
        return out[:ns] + p * out[ns:]

    p0 = 0.0 if valve is None else float(damping_and_slope(theta[0], valve)[0])
    x0 = steady_start(real, p0, crank.from_rad_s)
    t_eval = revolution_times(crank)
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), x0, t_eval=t_eval, rtol=rtol, atol=1e-10,
                    method="RK45", max_step=0.05)
    if not sol.success:
        raise RuntimeError(f"time-domain simulation failed: {sol.message}")
    xb = real.out @ sol.y + real.feed * r * np.sin(crank.phase(sol.t))
    return gauge(crank, sol.t, xb, time.perf_counter() - t0)
