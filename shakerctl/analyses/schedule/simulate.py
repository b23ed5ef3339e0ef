"""Verification: play a valve schedule into a time-domain simulation of the machine.

The simulation integrates the network's realisation (:mod:`.realisation`, the one the
envelope model uses), ``x' = A(C(t)) x + B(C(t)) [u, u']`` with the time-varying valve
coefficient ``C(t) = damping_lb_s_in(theta(t))`` of the piecewise-linear schedule.  No state
depends on ``C``, so the realisation is exact for a moving valve: ``C'(t)`` enters nowhere.
The crank is ``u = R sin(wt)``; the machine starts in the periodic steady state of the first
valve angle.  The achieved stroke is the peak-to-peak beam displacement ``max - min`` over each
crank revolution, as the thesis's bolt-head gauge read it.  The valve law is evaluated through
:func:`shakerctl.model.valve.damping_lb_s_in`, tabulated every 0.005 deg.  The integration is the
time-domain simulator's (:func:`shakerctl.solvers.integrators.lpv_integrator`: the realisation
marched in compiled code, RK4 on a grid through every sample and knot, tested against the same
realisation as a python-control system); the ``*_batch`` functions integrate several valve
programs as one system.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15; Test Apparatus (the stroke gauge).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.schedule.envelope import damping_and_slope
from shakerctl.analyses.schedule.realisation import Realisation
from shakerctl.model.params import ValveParams
from shakerctl.solvers.integrators import lpv_integrator
from shakerctl.solvers.timedomain import Drive, LpvEquations, SpeedRamp, ValveTable, revolution_pp

__all__ = ["SAMPLES_PER_CYCLE", "Simulation", "SpeedRamp", "SweepSimulation", "angle_path",
           "equations",
           "gauge", "revolution_times", "simulate_linear", "simulate_linear_batch",
           "simulate_sweep", "simulate_sweep_batch", "steady_start", "valve_table"]

SAMPLES_PER_CYCLE = 128


@dataclass(frozen=True)
class Simulation:
    """Time-domain run: per-cycle achieved stroke and the raw beam trace."""

    cycle_mid_s: NDArray[np.float64]
    pp_in: NDArray[np.float64]
    t_s: NDArray[np.float64]
    x_beam_in: NDArray[np.float64]
    seconds: float


def equations(real: Realisation) -> LpvEquations:
    """The realisation's equations for :func:`shakerctl.solvers.timedomain.lpv_system`."""
    return LpvEquations(real.a0, real.a1, real.b0, real.b1, real.out, real.feed,
                        real.crank_throw_in)


def valve_table(real: Realisation, valve: ValveParams | None) -> ValveTable | None:
    """The realisation's valve parameter over the angle: the valve law tabulated every
    0.005 deg (interpolated linearly); None without a valve."""
    if valve is None:
        return None
    grid = np.arange(0.0, valve.max_deg + 2 * 0.005, 0.005)
    return ValveTable(0.005, np.atleast_2d(real.parameter(damping_and_slope(grid, valve)[0])))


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
                    t_knots: NDArray[np.float64], theta: NDArray[np.float64]) -> Simulation:
    """Simulate ``real`` with ``C(t)`` from the piecewise-linear schedule.

    Parameters
    ----------
    real
        the machine's realisation (:func:`.realisation.lpv_realisation`, or the Maxwell one).
    valve, omega_rad_s
        the valve law and the crank speed (rad/s).
    t_knots, theta
        the schedule: valve angles (deg) at the knots (equally spaced, s).

    Returns
    -------
    Simulation
        the gauge's stroke of every whole revolution in the schedule's span, and the trace.

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15.
    """
    return simulate_linear_batch(real, valve, omega_rad_s, t_knots, [theta])[0]


def simulate_linear_batch(real: Realisation, valve: ValveParams, omega_rad_s: float,
                          t_knots: NDArray[np.float64], thetas: Sequence[NDArray[np.float64]]
                          ) -> list[Simulation]:
    """:func:`simulate_linear` of several schedules on the same knots, integrated together as
    one system.

    Parameters
    ----------
    real, valve, omega_rad_s, t_knots
        as :func:`simulate_linear`.
    thetas
        the schedules, each the valve angles (deg) at ``t_knots``.

    Returns
    -------
    list of Simulation
        one a schedule (each ``seconds`` the batch's integration time).

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15.
    """
    m = len(thetas)
    x0 = np.stack([steady_start(real, float(damping_and_slope(th[0], valve)[0]), omega_rad_s)
                   for th in thetas], axis=1).reshape(-1)
    period = 2.0 * np.pi / omega_rad_s
    n_cyc = int(np.floor(float(t_knots[-1]) / period + 1e-9))
    t_eval = np.linspace(0.0, n_cyc * period, n_cyc * SAMPLES_PER_CYCLE + 1)
    drive = Drive(SpeedRamp.constant(omega_rad_s), t_knots, np.stack(thetas))
    res = lpv_integrator(equations(real), valve_table(real, valve), m)(drive, x0, t_eval)
    mids: NDArray[np.float64] = (np.arange(n_cyc, dtype=float) + 0.5) * period
    return [Simulation(mids, revolution_pp(res.outputs[i], SAMPLES_PER_CYCLE), res.t_s,
                       res.outputs[i], res.seconds) for i in range(m)]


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
    pp = revolution_pp(x_beam_in, SAMPLES_PER_CYCLE)
    mid_phi = (np.arange(pp.shape[0], dtype=float) + 0.5) * 2.0 * np.pi
    mids = crank.time_at_phase(mid_phi)
    return SweepSimulation(mids, crank.speed(mids), pp, t_s, x_beam_in, seconds)


def steady_start(real: Realisation, damping_lb_s_in: float, omega_rad_s: float
                 ) -> NDArray[np.float64]:
    """The periodic steady state at phase 0 (``u = Im(R e^{j phi})``); rest at ``w = 0``."""
    r = real.crank_throw_in
    a, b = real.matrices(np.asarray(damping_lb_s_in))
    xs = np.linalg.solve(1j * omega_rad_s * np.eye(real.n_states) - a,
                         b @ np.array([r, 1j * omega_rad_s * r]))
    return np.asarray(np.imag(xs))


def simulate_sweep(real: Realisation, valve: ValveParams | None, crank: SpeedRamp,
                   t_knots: NDArray[np.float64], theta: NDArray[np.float64]
                   ) -> SweepSimulation:
    """Simulate ``real`` with the crank ``crank`` and ``C(t)`` from the piecewise-linear
    schedule (exact equations: ``u = R sin(phi(t))``, ``u' = R w(t) cos(phi(t))``).

    The machine starts in the periodic steady state of the first angle at the first speed
    (at rest from ``w = 0``).  ``valve`` None: a machine without a valve (``theta`` unused).

    Parameters
    ----------
    real, valve
        the machine's realisation and its valve law (None: no valve).
    crank
        the crank's speed program.
    t_knots, theta
        the valve program: angles (deg) at the knots (s).

    Returns
    -------
    SweepSimulation

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15; Test Apparatus (the stroke gauge).
    """
    return simulate_sweep_batch(real, valve, crank, t_knots, [theta])[0]


def simulate_sweep_batch(real: Realisation, valve: ValveParams | None, crank: SpeedRamp,
                         t_knots: NDArray[np.float64], thetas: Sequence[NDArray[np.float64]]
                         ) -> list[SweepSimulation]:
    """:func:`simulate_sweep` of several valve programs on the same knots, integrated together
    as one system.

    Parameters
    ----------
    real, valve, crank, t_knots
        as :func:`simulate_sweep`.
    thetas
        the valve programs, each the angles (deg) at ``t_knots``.

    Returns
    -------
    list of SweepSimulation
        the gauge's readings of each program in turn; every ``seconds`` is the time the one
        integration of the batch took.

    References
    ----------
    Affeldt, Brown & Gerrish (1989); Kramer (1967), Theoretical Analysis, Eq. 14-15.
    """
    m = len(thetas)
    p0 = [0.0 if valve is None else float(damping_and_slope(th[0], valve)[0]) for th in thetas]
    x0 = np.stack([steady_start(real, p, crank.from_rad_s) for p in p0], axis=1).reshape(-1)
    t_eval = revolution_times(crank)
    res = lpv_integrator(equations(real), valve_table(real, valve), m)(
        Drive(crank, t_knots, np.stack(thetas)), x0, t_eval, (0.0, float(t_eval[-1])))
    return [gauge(crank, res.t_s, res.outputs[i], res.seconds) for i in range(m)]
