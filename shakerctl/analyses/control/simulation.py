"""Time-domain verification of the loop: the machine, the stroke measurement, the valve.

The machine is integrated one controller interval ``h`` (half a revolution) at a time: the
network's realisation (:mod:`shakerctl.analyses.schedule.realisation`, RK45), or the extended
equations of motion of :mod:`shakerctl.solvers.dynamics` (LSODA) with the fitted effect, the
same models the schedule verifies on (:mod:`.schedule.simulate`, :mod:`.schedule.extended`).
Within an interval the valve moves linearly from its angle to the new command; the command is
first limited to ``[0, closed_deg]`` and then to the slew limit (``|d theta| <= rate h``), so
the valve's rate never exceeds it.

At the end of each interval the controller reads the stroke as the machine can measure it:
``max - min`` of the beam's displacement over the last revolution, smoothed by the envelope
detector (first-order low-pass, :data:`.plant.DETECTOR_REVOLUTIONS` revolutions, exact
discretisation).  The reference passes through the same detector model (half a revolution
late, then the low-pass), so that with the nominal plant the feedforward alone makes the error
vanish.  The command is ``theta_ff(t + h) + kp e + I`` with the gains of the table at the
target stroke and ``I' = ki e + (theta - theta_unlimited) / t_t`` (back-calculation
anti-windup, ``t_t = kp / ki``).  The open loop is the same run with zero gains: the schedule's
program played as it is.

The tracking error is the one of :func:`shakerctl.analyses.schedule.schedule`: ``max - min``
of the beam's displacement over each revolution against the target at its middle, after the
first two revolutions, rms relative to the end stroke.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15; Test Apparatus (the stroke gauge).
Astrom, K. J. and Hagglund, T. (2006). Advanced PID Control, ISA (anti-windup by
back-calculation).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from shakerctl.analyses.control.design import GainTable
from shakerctl.analyses.schedule.envelope import LpvEnvelope, damping_and_slope
from shakerctl.analyses.schedule.realisation import Realisation, decay_s, lpv_realisation
from shakerctl.model.assembly import assemble
from shakerctl.model.params import Plant, ValveParams

Arr = NDArray[np.float64]
SAMPLES_PER_INTERVAL = 32  #: beam samples per controller interval (64 a revolution)
MAX_PREROLL_S = 6.0  #: the extended model's settling at the first angle, at most


@dataclass(frozen=True)
class Machine:
    """A machine to integrate: ``x' = rhs(t, x, theta)``, the beam ``beam(x)``, the start."""

    rhs: Callable[[float, Arr, float], Arr]
    beam: Callable[[Arr, Arr], Arr]  #: beam (in) of states ``(n, k)`` at times ``(k,)``
    x0: Arr
    method: str
    rtol: float


def _table(valve: ValveParams, transform: Callable[[Arr], Arr] | None = None
           ) -> tuple[list[float], float]:
    d_deg = 0.005
    grid = np.arange(0.0, valve.max_deg + 2 * d_deg, d_deg)
    c = damping_and_slope(grid, valve)[0]
    return (transform(c) if transform is not None else c).tolist(), d_deg


def _lookup(tab: list[float], d_deg: float, theta: float) -> float:
    pos = min(max(theta / d_deg, 0.0), float(len(tab) - 2))
    i = int(pos)
    return tab[i] + (tab[i + 1] - tab[i]) * (pos - i)


def linear_machine(real: Realisation, valve: ValveParams, omega_rad_s: float,
                   theta0_deg: float) -> Machine:
    """The network's realisation, started in the periodic steady state of ``theta0_deg``."""
    r = real.crank_throw_in
    ns = real.n_states
    g = np.block([[real.a0, real.b0], [real.a1, real.b1]])
    tab, d_deg = _table(valve, lambda c: np.asarray(real.parameter(c)))
    z = np.zeros(ns + 2)
    rw = r * omega_rad_s

    def rhs(t: float, x: Arr, theta: float) -> Arr:
        p = _lookup(tab, d_deg, theta)
        z[:ns] = x
        z[ns] = r * math.sin(omega_rad_s * t)
        z[ns + 1] = rw * math.cos(omega_rad_s * t)
        w = g @ z
        return np.asarray(w[:ns] + p * w[ns:])

    c0 = damping_and_slope(theta0_deg, valve)[0]
    a, b = real.matrices(np.asarray(c0))
    xs = np.linalg.solve(1j * omega_rad_s * np.eye(ns) - a, b @ np.array([r, 1j * rw]))
    out, feed = real.out, real.feed * r

    def beam(x: Arr, t: Arr) -> Arr:
        return np.asarray(out @ x + feed * np.sin(omega_rad_s * t))

    return Machine(rhs, beam, np.asarray(np.imag(xs)), "RK45", 1e-8)


def extended_machine(plant: Plant, valve: ValveParams, omega_rad_s: float, theta0_deg: float,
                     effect: Any) -> Machine:
    """The extended equations of motion with ``effect``, settled at ``theta0_deg`` from rest
    (as :func:`shakerctl.analyses.schedule.extended.simulate_extended` does)."""
    from shakerctl.solvers import dynamics
    from shakerctl.solvers.build import build_model

    c0 = float(damping_and_slope(theta0_deg, valve)[0])
    net = plant.network
    real = lpv_realisation(net, assemble(net, plant.k))
    model = build_model([plant], np.array([c0]), effect)
    transform = None
    if getattr(model.damper, "name", "") == "orifice_quadratic":
        env = LpvEnvelope(real, omega_rad_s)

        def transform(c: Arr) -> Arr:  # viscous C -> c2 at the steady valve velocity
            v_amp = np.abs(env.steady(c) @ real.vrel_out + real.vrel_du * env.u_env[1])
            return np.asarray(model.damper.c2_for(c, v_amp))  # type: ignore[attr-defined]
    tab, d_deg = _table(valve, transform)
    om = np.array([omega_rad_s])
    coeff = model.coeff

    def rhs(t: float, x: Arr, theta: float) -> Arr:
        coeff[0] = _lookup(tab, d_deg, theta)
        dx, _ = dynamics.rhs(model, np.array([t]), x[:, None], om)
        return np.asarray(dx[:, 0])

    period = 2.0 * math.pi / omega_rad_s
    t_pre = min(decay_s(real, max(c0, 1e-3), 1e-3), MAX_PREROLL_S)
    t_pre = math.ceil(t_pre / period) * period
    pre = solve_ivp(lambda t, x: rhs(t, x, theta0_deg), (-t_pre, 0.0),
                    np.zeros(model.n_states), rtol=1e-7, atol=1e-9, method="LSODA")
    if not pre.success:
        raise RuntimeError(f"extended pre-roll failed: {pre.message}")
    bx = model.beam_x

    def beam(x: Arr, t: Arr) -> Arr:
        return np.asarray(x[bx])

    return Machine(rhs, beam, np.asarray(pre.y[:, -1]), "LSODA", 1e-7)


@dataclass(frozen=True)
class Loop:
    """What the simulated controller knows: the feedforward, the target, the gains."""

    omega_rad_s: float
    t_ff_s: Arr
    theta_ff_deg: Arr
    target: Callable[[Arr], Arr]  #: target stroke (in) at times (s)
    gains: GainTable | None  #: None: open loop
    rate_limit_deg_s: float
    closed_deg: float
    detector_tau_s: float


@dataclass(frozen=True)
class Run:
    """One simulated run: the valve, the measurement and the per-revolution stroke."""

    t_s: Arr  #: controller instants
    valve_deg: Arr
    measured_pp_in: Arr
    reference_pp_in: Arr
    cycle_t_s: Arr
    cycle_pp_in: Arr
    max_rate_deg_s: float


def simulate(machine: Machine, loop: Loop, t_end_s: float) -> Run:
    """Integrate ``machine`` under ``loop`` for ``t_end_s`` (see the module docstring)."""
    w = loop.omega_rad_s
    period = 2.0 * math.pi / w
    h = period / 2.0
    m = SAMPLES_PER_INTERVAL
    n = int(math.ceil(t_end_s / h - 1e-9))
    n += n % 2  # whole revolutions
    dt = h / m
    # one revolution at the first angle before t = 0 fills the gauge's window
    theta = float(loop.theta_ff_deg[0])
    x = machine.x0
    samples: list[Arr] = []
    for k in (-2, -1):
        t_eval = (k + np.arange(1, m + 1, dtype=float) / m) * h
        sol = solve_ivp(lambda t, y: machine.rhs(t, y, theta), (k * h, (k + 1) * h), x,
                        t_eval=t_eval, rtol=machine.rtol, atol=1e-10, method=machine.method)
        x = sol.y[:, -1]
        samples.append(machine.beam(sol.y, sol.t))
    a = math.exp(-h / loop.detector_tau_s)
    win = np.concatenate(samples)
    raw = float(win.max() - win.min())
    y_meas = raw
    r0 = float(loop.target(np.array([0.0]))[0])
    r_meas = r0
    integ = 0.0
    step = loop.rate_limit_deg_s * h
    ts: Arr = np.arange(n + 1, dtype=float) * h
    ff = np.interp(ts, loop.t_ff_s, loop.theta_ff_deg)
    r_late = loop.target(np.maximum(ts - period / 2.0, 0.0))
    r_now = loop.target(ts)
    valve = np.empty(n + 1)
    meas = np.empty(n + 1)
    ref = np.empty(n + 1)
    valve[0], meas[0], ref[0] = theta, y_meas, r_meas
    beam_all: list[Arr] = []
    for k in range(n):
        e = r_meas - y_meas
        kp, ki = loop.gains.at(float(r_now[k])) if loop.gains is not None else (0.0, 0.0)
        want = float(ff[k + 1]) + kp * e + integ
        cmd = min(max(want, 0.0), loop.closed_deg)
        cmd = min(max(cmd, theta - step), theta + step)
        if ki > 0.0:
            integ += h * ki * e + h * (cmd - want) * ki / max(kp, ki * h)
        th0, th1 = theta, cmd
        t0 = k * h
        slope = (th1 - th0) / h
        t_eval = t0 + np.arange(1, m + 1, dtype=float) * dt
        sol = solve_ivp(lambda t, y, t0=t0, th0=th0, slope=slope:
                        machine.rhs(t, y, th0 + slope * (t - t0)),
                        (t0, t0 + h), x, t_eval=t_eval, rtol=machine.rtol, atol=1e-10,
                        method=machine.method)
        if not sol.success:
            raise RuntimeError(f"closed-loop simulation failed: {sol.message}")
        x = sol.y[:, -1]
        beam = machine.beam(sol.y, sol.t)
        beam_all.append(beam)
        samples = [samples[1], beam]
        win = np.concatenate(samples)
        raw = float(win.max() - win.min())
        y_meas = a * y_meas + (1.0 - a) * raw
        r_meas = a * r_meas + (1.0 - a) * float(r_late[k + 1])
        theta = th1
        valve[k + 1], meas[k + 1], ref[k + 1] = theta, y_meas, r_meas
    xb = np.concatenate(beam_all).reshape(n // 2, 2 * m)
    pp: Arr = np.asarray(xb.max(axis=1) - xb.min(axis=1), dtype=float)
    mids: Arr = (np.arange(n // 2, dtype=float) + 0.5) * period
    rate = float(np.max(np.abs(np.diff(valve))) / h) if n else 0.0
    return Run(ts, valve, meas, ref, mids, pp, rate)


def rms_rel(run: Run, target: Callable[[Arr], Arr], end_pp_in: float,
            skip_cycles: int = 2) -> float:
    """rms of ``run``'s per-revolution stroke against the target, after ``skip_cycles``
    revolutions, relative to ``end_pp_in``."""
    e = (run.cycle_pp_in - target(run.cycle_t_s))[skip_cycles:]
    return float(np.sqrt(np.mean(e**2)) / max(abs(end_pp_in), 1e-12))
