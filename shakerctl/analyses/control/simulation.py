"""Time-domain verification of the loop: the machine, the stroke measurement, the valve.

The machine is integrated one controller interval ``h`` (half a revolution) at a time by the
time-domain simulator, from the state the interval before left: the network's realisation
(:mod:`shakerctl.analyses.schedule.realisation`,
:func:`shakerctl.solvers.integrators.lpv_integrator`), or the extended equations of motion of
:mod:`shakerctl.solvers.dynamics` with the fitted effect
(:func:`shakerctl.solvers.integrators.model_integrator`: the compiled march of a model linear
within each contact mode, else python-control's LSODA), the same integrations the schedule
verifies on (:mod:`.schedule.simulate`, :mod:`.schedule.extended`).  The controller is
sampled, so it is not a python-control system of its own: between its instants the valve
program is known, and each interval is one simulator call with that program.  Several loops
on the same machine (the open and the closed loop) advance interval by interval together as
one batch.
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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.control.design import GainTable
from shakerctl.analyses.schedule.envelope import damping_and_slope
from shakerctl.analyses.schedule.extended import extended_run
from shakerctl.analyses.schedule.realisation import Realisation
from shakerctl.analyses.schedule.simulate import equations, steady_start
from shakerctl.model.machine import Configuration
from shakerctl.model.params import ValveParams
from shakerctl.solvers.integrators import Integrator, lpv_integrator, model_integrator
from shakerctl.solvers.timedomain import Drive, SpeedRamp, ValveTable

Arr = NDArray[np.float64]
SAMPLES_PER_INTERVAL = 32  #: beam samples per controller interval (64 a revolution)
D_DEG = 0.005  #: the valve tables' angle step


@dataclass(frozen=True, eq=False)
class Machine:
    """A machine to integrate: a batch integrator (one member a loop, outputs the members'
    beams: ``run(drive, x0, t_eval_s, t_span_s)``, :data:`~shakerctl.solvers.timedomain.
    Integrator`), the members' common state at ``t = 0``, the crank speed and the members."""

    run: Integrator
    omega_rad_s: float
    x0: Arr
    members: int


def _grid(valve: ValveParams) -> Arr:
    return np.arange(0.0, valve.max_deg + 2 * D_DEG, D_DEG)


def linear_machine(real: Realisation, valve: ValveParams, omega_rad_s: float,
                   theta0_deg: float, members: int = 1) -> Machine:
    """The network's realisation, started in the periodic steady state of ``theta0_deg``
    (``members`` copies, one a loop; the valve law tabulated every :data:`D_DEG`)."""
    grid = _grid(valve)
    table = ValveTable.of(grid, np.asarray(real.parameter(damping_and_slope(grid, valve)[0])))
    x0 = steady_start(real, float(damping_and_slope(theta0_deg, valve)[0]), omega_rad_s)
    return Machine(lpv_integrator(equations(real), table, members), omega_rad_s,
                   np.repeat(x0[:, None], members, axis=1).reshape(-1), members)


def extended_machine(plant: Configuration, valve: ValveParams, omega_rad_s: float,
                     theta0_deg: float, effect: Any, members: int = 1) -> Machine:
    """The extended equations of motion with ``effect``, settled at ``theta0_deg`` from the
    linear steady state (as :func:`shakerctl.analyses.schedule.extended.simulate_extended`
    does; ``members`` copies, one a loop)."""
    crank = SpeedRamp.constant(omega_rad_s)
    n_angles = int(round(valve.max_deg / D_DEG)) + 1
    model, table, t_pre, start = extended_run(plant, valve, crank, [theta0_deg] * members,
                                              effect, np.array([omega_rad_s]), n_angles)
    drive = Drive(crank, np.array([0.0, 1.0]), np.full((members, 2), theta0_deg))
    run = model_integrator(model, table, crank, rtol=1e-7, atol=1e-10)
    x0 = run(drive, start, np.array([0.0]), (-t_pre, 0.0)).x_end
    return Machine(run, omega_rad_s, x0, members)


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


def simulate(machine: Machine, loops: Sequence[Loop], t_end_s: float) -> list[Run]:
    """Integrate ``machine`` under ``loops`` for ``t_end_s`` (see the module docstring).

    Parameters
    ----------
    machine
        the batch machine, one member a loop (:func:`linear_machine`,
        :func:`extended_machine` with ``members=len(loops)``).
    loops
        the controllers (the same crank speed, the machine's).
    t_end_s
        the run's length (s), rounded up to whole revolutions.

    Returns
    -------
    list of Run
        one a loop, in the order of ``loops``.

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15; Test Apparatus (the stroke gauge).
    """
    w = machine.omega_rad_s
    period = 2.0 * math.pi / w
    h = period / 2.0
    m = SAMPLES_PER_INTERVAL
    k_n = len(loops)
    assert k_n == machine.members
    n = int(math.ceil(t_end_s / h - 1e-9))
    n += n % 2  # whole revolutions
    crank = SpeedRamp.constant(w)

    def step(x: Arr, t0: float, th0: Arr, th1: Arr) -> tuple[Arr, Arr]:
        res = machine.run(Drive(crank, np.array([t0, t0 + h]), np.stack([th0, th1], axis=1)),
                          x, t0 + np.arange(1, m + 1, dtype=float) * (h / m), (t0, t0 + h))
        return res.x_end, res.outputs

    # one revolution at the first angle before t = 0 fills the gauge's window
    theta = np.array([float(lp.theta_ff_deg[0]) for lp in loops])
    x = machine.x0
    samples: list[Arr] = []
    for k in (-2, -1):
        x, beam = step(x, k * h, theta, theta)
        samples.append(beam)
    a = math.exp(-h / loops[0].detector_tau_s)
    win = np.concatenate(samples, axis=1)
    y_meas = win.max(axis=1) - win.min(axis=1)
    r_meas = np.array([float(lp.target(np.array([0.0]))[0]) for lp in loops])
    integ = np.zeros(k_n)
    ts: Arr = np.arange(n + 1, dtype=float) * h
    ff = [np.interp(ts, lp.t_ff_s, lp.theta_ff_deg) for lp in loops]
    r_late = [lp.target(np.maximum(ts - period / 2.0, 0.0)) for lp in loops]
    r_now = [lp.target(ts) for lp in loops]
    valve = np.empty((k_n, n + 1))
    meas = np.empty((k_n, n + 1))
    ref = np.empty((k_n, n + 1))
    valve[:, 0], meas[:, 0], ref[:, 0] = theta, y_meas, r_meas
    beam_all: list[Arr] = []
    for k in range(n):
        cmd = np.empty(k_n)
        for i, lp in enumerate(loops):
            e = r_meas[i] - y_meas[i]
            kp, ki = lp.gains.at(float(r_now[i][k])) if lp.gains is not None else (0.0, 0.0)
            want = float(ff[i][k + 1]) + kp * e + integ[i]
            c = min(max(want, 0.0), lp.closed_deg)
            lim = lp.rate_limit_deg_s * h
            cmd[i] = min(max(c, theta[i] - lim), theta[i] + lim)
            if ki > 0.0:
                integ[i] += h * ki * e + h * (cmd[i] - want) * ki / max(kp, ki * h)
        x, beam = step(x, k * h, theta, cmd)
        beam_all.append(beam)
        samples = [samples[1], beam]
        win = np.concatenate(samples, axis=1)
        y_meas = a * y_meas + (1.0 - a) * (win.max(axis=1) - win.min(axis=1))
        r_meas = a * r_meas + (1.0 - a) * np.array([float(r[k + 1]) for r in r_late])
        theta = cmd
        valve[:, k + 1], meas[:, k + 1], ref[:, k + 1] = theta, y_meas, r_meas
    xb = np.concatenate(beam_all, axis=1).reshape(k_n, n // 2, 2 * m)
    pp: Arr = np.asarray(xb.max(axis=2) - xb.min(axis=2), dtype=float)
    mids: Arr = (np.arange(n // 2, dtype=float) + 0.5) * period
    rate = (np.max(np.abs(np.diff(valve, axis=1)), axis=1) / h) if n else np.zeros(k_n)
    return [Run(ts, valve[i], meas[i], ref[i], mids, pp[i], float(rate[i]))
            for i in range(k_n)]


def rms_rel(run: Run, target: Callable[[Arr], Arr], end_pp_in: float,
            skip_cycles: int = 2) -> float:
    """rms of ``run``'s per-revolution stroke against the target, after ``skip_cycles``
    revolutions, relative to ``end_pp_in``."""
    e = (run.cycle_pp_in - target(run.cycle_t_s))[skip_cycles:]
    return float(np.sqrt(np.mean(e**2)) / max(abs(end_pp_in), 1e-12))
