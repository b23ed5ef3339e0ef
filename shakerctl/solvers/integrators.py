"""The time-domain simulator's integrators for many drives: the compiled march where it applies.

A schedule's verification, a run-up and a loop's intervals integrate one machine under many
drives (:class:`~shakerctl.solvers.drive.Drive`).  :func:`model_integrator` prepares the
extended equations of motion once: the compiled march of
:mod:`shakerctl.solvers.program_march` for a model linear within each contact mode and affine
in the valve coefficient, else :func:`shakerctl.solvers.timedomain.simulate` of
:func:`~shakerctl.solvers.timedomain.extended_system` (python-control); :func:`lpv_integrator`
marches the network's LPV realisation (the equations of
:func:`~shakerctl.solvers.timedomain.lpv_system`).  Each returns ``run(drive, x0, t_eval_s,
t_span_s=None, pre_roll_s=0.0) -> Response``.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from shakerctl.solvers import program_march
from shakerctl.solvers.drive import Drive, SpeedRamp, ValveTable
from shakerctl.solvers.dynamics import Model
from shakerctl.solvers.timedomain import LpvEquations, Response, extended_system, simulate

__all__ = ["Integrator", "lpv_integrator", "model_integrator", "simulate_model"]

FArray = NDArray[np.float64]

Integrator = Callable[..., Response]


def model_integrator(model: Model, table: ValveTable | None,
                     crank: SpeedRamp | tuple[SpeedRamp, ...], *, method: str = "LSODA",
                     rtol: float = 1e-7, atol: float = 1e-9,
                     max_step_s: float = math.inf) -> Integrator:
    """The extended equations of motion of ``model`` as one integrator for many drives:
    ``run(drive, x0, t_eval_s, t_span_s=None, pre_roll_s=0.0) -> Response`` (the arguments of
    :func:`simulate`; outputs ``x_beam``, one a member).

    A model linear within each contact mode and affine in the valve coefficient, under one
    crank (:func:`shakerctl.solvers.program_march.supported`), is marched in compiled code
    (:class:`shakerctl.solvers.program_march.Marcher`: RK4 with the contact switches
    located, prepared once here); any other is :func:`simulate` of :func:`extended_system`
    (python-control, ``solve_ivp(method, rtol, atol, max_step_s)``).

    Parameters
    ----------
    model, table
        as :func:`extended_system` takes them (no measurement chain, no external force).
    crank
        the drives' crank (its kind: one :class:`SpeedRamp`, or one a member).
    method, rtol, atol, max_step_s
        the python-control path's integrator.

    Returns
    -------
    callable

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15.
    """
    marcher = program_march.prepare(model, table, crank)
    if marcher is not None:
        prepared = marcher
        m, bx = int(model.coeff.shape[0]), model.beam_x

        def run_march(drive: Drive, x0: FArray, t_eval_s: FArray,
                      t_span_s: tuple[float, float] | None = None,
                      pre_roll_s: float = 0.0) -> Response:
            states, x_end, seconds = _march(prepared, drive, x0, t_eval_s, t_span_s,
                                            pre_roll_s)
            return Response(np.asarray(t_eval_s, float), states,
                            states[bx * m:(bx + 1) * m], x_end, seconds)
        return run_march
    system = extended_system(model, table)

    def run(drive: Drive, x0: FArray, t_eval_s: FArray,
            t_span_s: tuple[float, float] | None = None, pre_roll_s: float = 0.0) -> Response:
        return simulate(system, drive, x0, t_eval_s, t_span_s, method=method, rtol=rtol,
                        atol=atol, max_step_s=max_step_s, pre_roll_s=pre_roll_s)
    return run


def _march(marcher: program_march.Marcher, drive: Drive, x0: FArray, t_eval_s: FArray,
           t_span_s: tuple[float, float] | None, pre_roll_s: float
           ) -> tuple[FArray, FArray, float]:
    """``marcher.march`` over the span of :func:`simulate` (from ``t_span_s[0]``, else the first
    evaluation time, less the pre-roll): states at ``t_eval_s``, the end state, seconds."""
    start = float(t_eval_s[0]) if t_span_s is None else float(t_span_s[0])
    return marcher.march(drive, x0, t_eval_s, start - pre_roll_s)


def lpv_integrator(real: LpvEquations, table: ValveTable | None,
                   members: int = 1) -> Integrator:
    """The network's LPV realisation (the equations of :func:`lpv_system`) as one integrator
    for many drives: ``run(drive, x0, t_eval_s, t_span_s=None, pre_roll_s=0.0) -> Response``,
    outputs ``x_beam`` (one a member), marched in compiled code
    (:func:`shakerctl.solvers.program_march.lpv_marcher`; one crank for every member).

    Parameters
    ----------
    real, table, members
        as :func:`lpv_system` takes them.

    Returns
    -------
    callable

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15.
    """
    marcher = program_march.lpv_marcher(real.a0, real.a1, real.b0, real.b1,
                                        real.crank_throw_in, table, members)
    ns, out, feed = real.a0.shape[0], real.out, real.feed * real.crank_throw_in

    def run(drive: Drive, x0: FArray, t_eval_s: FArray,
            t_span_s: tuple[float, float] | None = None, pre_roll_s: float = 0.0) -> Response:
        states, x_end, seconds = _march(marcher, drive, x0, t_eval_s, t_span_s, pre_roll_s)
        crank = drive.crank
        assert isinstance(crank, SpeedRamp)
        sin_phi = np.sin([crank.at(float(t))[0] for t in t_eval_s])
        beams = np.einsum("j,jmt->mt", out, states.reshape(ns, members, -1)) + feed * sin_phi
        return Response(np.asarray(t_eval_s, float), states, beams, x_end, seconds)
    return run


def simulate_model(model: Model, table: ValveTable | None, drive: Drive, x0: FArray,
                   t_eval_s: FArray, t_span_s: tuple[float, float] | None = None, *,
                   method: str = "LSODA", rtol: float = 1e-7, atol: float = 1e-9,
                   max_step_s: float = math.inf, pre_roll_s: float = 0.0) -> Response:
    """The extended equations of motion of ``model`` under ``drive``, read at ``t_eval_s``:
    :func:`model_integrator`'s integrator run once (the compiled march where it applies,
    else python-control's ``solve_ivp(method, ...)``); the other arguments as
    :func:`simulate` takes them (the pre-roll: the drive before the span's start, the valve
    held at its first angle and the crank at its first speed).

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15.
    """
    run = model_integrator(model, table, drive.crank, method=method, rtol=rtol, atol=atol,
                           max_step_s=max_step_s)
    return run(drive, x0, t_eval_s, t_span_s, pre_roll_s)
