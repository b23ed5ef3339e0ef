"""The machine in the time domain: one python-control simulator for every check that needs one.

The machine is a python-control ``NonlinearIOSystem`` of equations derived from its network,
either

* :func:`lpv_system` -- the network's LPV realisation ``x' = (A0 + p A1) x + (B0 + p B1)
  [u, u']`` (:mod:`shakerctl.analyses.schedule.realisation`; ``p`` the valve coefficient or its
  inverse), or
* :func:`extended_system` -- the extended equations of motion
  (:func:`shakerctl.solvers.dynamics.rhs`, a batch of points), optionally with the
  accelerometer's chain as more states (:mod:`shakerctl.solvers.measurement_states`: the
  low-pass, and the accelerometer's mount of a ``bracket`` effect) and an external force on a
  body as more inputs (:mod:`shakerctl.solvers.body_force`, for a force law closed around the
  machine with ``control.interconnect``).

Neither has a state that contains the valve coefficient, so a coefficient that moves with the
valve is exact.  The drive (:class:`Drive`, :mod:`shakerctl.solvers.drive`) is the crank's
speed program (:class:`SpeedRamp`: ``phi(t) = integral of w dt``, ``u = u(phi)``, ``u' = w
du/dphi``, ``u'' = w^2 d2u/dphi2 + w' du/dphi``) and the valve program, piecewise linear through
its knots and held outside them.
The valve angle (deg) is the system's one input: python-control interpolates an input
linearly between its time points, which is the piecewise-linear program exactly.  The crank is
the system's parameter ``crank``.  A :class:`ValveTable` turns the angle (and, for a law that
depends on it, the crank speed) into the coefficient the equations take.

:func:`simulate` integrates one system under one drive with ``control.input_output_response``
(adaptive ``solve_ivp``; method, tolerances and the largest step as arguments), optionally after
a pre-roll at the drive's first valve angle and speed, and returns one :class:`Response`: the
times, the states, the outputs and the beam's displacement.  :func:`revolution_pp` reads the
stroke gauge (``max - min`` over each revolution).

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15; Test Apparatus (the stroke gauge).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from shakerctl.model.scenario import MeasurementModel
from shakerctl.solvers.body_force import BodyForce
from shakerctl.solvers.drive import Drive, SpeedRamp, ValveTable, crank_program
from shakerctl.solvers.dynamics import Model, rhs
from shakerctl.solvers.measurement_states import AccelChain

__all__ = ["Drive", "LpvEquations", "Response", "SpeedRamp", "ValveTable", "extended_system",
           "linear_response", "lpv_system", "revolution_pp", "simulate"]

FArray = NDArray[np.float64]
READINGS = ("x_beam", "a_beam", "a_beam_filtered", "u", "v_rel")  #: a measured system's outputs


@dataclass(frozen=True, eq=False)
class Response:
    """One integration: the evaluation times (s), the states ``(n_states, n_t)``, the outputs
    ``(n_outputs, n_t)`` (the beam's displacement of each member first, in), the state at the
    end of the span and the wall time of the integration (s)."""

    t_s: FArray
    states: FArray
    outputs: FArray
    x_end: FArray
    seconds: float

    @property
    def x_beam_in(self) -> FArray:
        """The (first) member's beam displacement, in."""
        return np.asarray(self.outputs[0])


@dataclass(frozen=True, eq=False)
class LpvEquations:
    """The network's LPV realisation as :func:`lpv_system` takes it:
    ``x' = (a0 + p a1) x + (b0 + p b1) [u, u']`` and the beam ``out . x + feed u``, with
    ``u = R sin(phi)``, ``R = crank_throw_in`` (in); from
    :class:`shakerctl.analyses.schedule.realisation.Realisation`."""

    a0: FArray
    a1: FArray
    b0: FArray  #: (n, 2): columns u and u'
    b1: FArray
    out: FArray
    feed: float
    crank_throw_in: float


def _valve_inputs(table: ValveTable | None, members: int) -> list[str]:
    if table is None:
        return []
    return ["valve_deg"] if members == 1 else [f"valve_deg[{i}]" for i in range(members)]


def lpv_system(real: LpvEquations, table: ValveTable | None, members: int = 1,
               name: str = "shaker-lpv") -> control.NonlinearIOSystem:
    """The network's LPV realisation as a python-control system.

    Parameters
    ----------
    real
        the realisation's equations.
    table
        ``p`` over the valve angle (the system's inputs ``valve_deg``); None: ``p = 0`` and no
        input (a machine without a valve).
    members
        copies of the machine integrated together, each with its own valve input (states
        ``x[i::members]`` the member ``i``'s).
    name
        the system's name.

    Returns
    -------
    control.NonlinearIOSystem
        inputs ``valve_deg`` (one a member; none without a table), outputs ``x_beam`` (one a
        member), parameter ``crank`` (a :class:`SpeedRamp`).

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15.
    """
    r, ns, m = real.crank_throw_in, real.a0.shape[0], members
    # x' = G0 z + p G1 z with z = [x, u, u']: one matrix product per evaluation
    g = np.block([[real.a0, real.b0], [real.a1, real.b1]])
    z = np.zeros((ns + 2, m))
    coeff = None if table is None else table.lookup()
    p = np.zeros(m)
    out, feed = real.out, real.feed * r

    def updfcn(t: float, x: FArray, u: FArray, params: dict[str, Any]) -> FArray:
        phi, w, _ = params["crank"].at(t)
        if coeff is not None:
            for i in range(m):
                p[i] = coeff(float(u[i]), w)
        z[:ns] = x.reshape(ns, m)
        z[ns] = r * math.sin(phi)
        z[ns + 1] = r * w * math.cos(phi)
        v = g @ z
        return np.asarray(v[:ns] + p * v[ns:]).reshape(-1)

    def outfcn(t: float, x: FArray, u: FArray, params: dict[str, Any]) -> FArray:
        return np.asarray(out @ x.reshape(ns, m) + feed * math.sin(params["crank"].at(t)[0]))

    return control.nlsys(updfcn, outfcn, inputs=_valve_inputs(table, m),
                         outputs=["x_beam"] if m == 1 else [f"x_beam[{i}]" for i in range(m)],
                         states=ns * m, params={"crank": SpeedRamp.constant(0)}, name=name)


def extended_system(model: Model, table: ValveTable | None,
                    measurement: MeasurementModel | None = None,
                    crank: SpeedRamp | tuple[SpeedRamp, ...] | None = None,
                    name: str = "shaker-nonlinear", force_on: BodyForce | None = None,
                    outputs: tuple[str, ...] = READINGS) -> control.NonlinearIOSystem:
    """The extended equations of motion (:func:`shakerctl.solvers.dynamics.rhs`) as a
    python-control system.

    Parameters
    ----------
    model
        a batch (:func:`shakerctl.solvers.build.build_model`), its points integrated together
        (states ``x[i::batch]`` the point ``i``'s); with a ``table`` each point's valve
        coefficient is set from its input at every evaluation.
    table
        the coefficient over the valve angle (and crank speed), the inputs ``valve_deg``;
        None: the model's coefficients and no input.
    measurement
        with it, the accelerometer's chain integrated alongside
        (:class:`~shakerctl.solvers.measurement_states.AccelChain`): after the mechanical
        states, the low-pass's ``a_filt, a_filt_dot`` and, when ``accel_bracket_hz`` is finite,
        the mount's ``x_mount, v_mount`` (each one a point; states ``x[i::batch]`` still the
        point ``i``'s), and the outputs ``["x_beam", "a_beam", "a_beam_filtered", "u",
        "v_rel"]`` (each one a point; ``a_beam`` the beam's acceleration, ``a_beam_filtered``
        the low-passed reading, the mount's with a mount; ``v_rel`` 0 without a valve: every
        output finite, as ``control.interconnect`` needs); without, ``x_beam`` (one a point).
    crank
        the default of the parameter ``crank``: a :class:`SpeedRamp`, or one a point (a
        tuple; the points at their own speeds), default :meth:`SpeedRamp.constant` at 0.
    name
        the system's name.
    force_on
        an external force on a body (:class:`~shakerctl.solvers.body_force.BodyForce`): the
        inputs ``f_<body>`` (lb, one a point), after the valve's.
    outputs
        with a measurement, the outputs kept (of :data:`READINGS`, in that order): without
        ``a_beam`` and ``v_rel`` they are read from the states and the crank alone, not from
        the equations (cheaper at many output times; no feedthrough of a force input).

    Returns
    -------
    control.NonlinearIOSystem
        states named as in :mod:`shakerctl.solvers.dynamics` (a batch of one), parameter
        ``crank`` (``w`` at least 1e-9 rad/s in the equations).

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15; Test Apparatus (the accelerometer).
    """
    n, bv, bx = model.n_states, model.beam_v, model.beam_x
    m = int(model.coeff.shape[0])
    coeff = model.coeff  # the batch's (m,) array, set in place from the inputs
    lookup = None if table is None else table.lookup()
    kin, r = model.kin, model.r
    nv = 0 if table is None else m
    col = None if force_on is None else force_on.column

    programs: dict[int, tuple[object, Callable[[float], FArray]]] = {}

    def crank_at(t: float, params: dict[str, Any]) -> FArray:
        crank = params["crank"]  # one for all, or one a point: rows (phi, w, w')
        if id(crank) not in programs:  # keyed by identity, the crank kept alive with it
            programs.clear()
            programs[id(crank)] = (crank, crank_program(crank))
        return programs[id(crank)][1](t)

    def mech(t: float, x: FArray, u: FArray, params: dict[str, Any]
             ) -> tuple[FArray, FArray, FArray]:
        at = crank_at(t, params)
        if lookup is not None:
            for i in range(m):
                coeff[i] = lookup(float(u[i]), float(at[min(i, len(at) - 1), 1]))
        uu, du, d2u = kin.crank(at[:, 0], r)
        we = np.maximum(at[:, 1], 1e-9)
        d2u = d2u + du * at[:, 2] / (we * we)
        dx, vr = rhs(model, np.full(len(at), t), x[:n * m].reshape(n, m), we, cv=(uu, du, d2u))
        if col is not None:
            dx = dx + col * u[nv:nv + m]
        return dx, vr, np.asarray(uu, dtype=float)

    def labels(names: list[str]) -> list[str]:
        return names if m == 1 else [f"{s}[{i}]" for s in names for i in range(m)]

    inputs = _valve_inputs(table, m) + ([] if force_on is None else labels([force_on.label]))
    params = {"crank": SpeedRamp.constant(0) if crank is None else crank}
    if measurement is None:
        def updfcn(t: float, x: FArray, u: FArray, params: dict[str, Any]) -> FArray:
            return mech(t, x, u, params)[0].reshape(-1)

        def outfcn(t: float, x: FArray, u: FArray, params: dict[str, Any]) -> FArray:
            return np.asarray(x.reshape(n, m)[bx])

        return control.nlsys(updfcn, outfcn, inputs=inputs, outputs=labels(["x_beam"]),
                             states=model.state_names if m == 1 else n * m, params=params,
                             name=name)
    chain = AccelChain.of(measurement)
    k = chain.n_states

    def updfcn_f(t: float, x: FArray, u: FArray, params: dict[str, Any]) -> FArray:
        dx = mech(t, x, u, params)[0]
        xs = x.reshape(n + k, m)
        return np.concatenate([dx, chain.rates(xs[n:], xs[bx], xs[bv], dx[bv])]).reshape(-1)

    if set(outputs) - set(READINGS):
        raise ValueError(f"outputs among {READINGS}, got {outputs}")
    chosen = [o for o in READINGS if o in outputs]
    by_equations = "a_beam" in chosen or "v_rel" in chosen

    def outfcn_f(t: float, x: FArray, u: FArray, params: dict[str, Any]) -> FArray:
        xs = x.reshape(n + k, m)
        sig = {"x_beam": xs[bx], "a_beam_filtered": xs[n]}
        if by_equations:
            dx, vr, uu = mech(t, x, u, params)
            sig.update(a_beam=dx[bv], v_rel=vr if model.has_valve else np.zeros(m))
        elif "u" in chosen:
            uu = kin.crank(crank_at(t, params)[:, 0], r)[0]
        if "u" in chosen:
            sig["u"] = np.broadcast_to(uu, (m,))
        return np.concatenate([sig[o] for o in chosen])

    return control.nlsys(updfcn_f, outfcn_f, inputs=inputs, outputs=labels(chosen),
                         states=(model.state_names + chain.names if m == 1 else (n + k) * m),
                         params=params, name=name)


def simulate(system: control.NonlinearIOSystem, drive: Drive, x0: FArray,
             t_eval_s: FArray | None, t_span_s: tuple[float, float] | None = None, *,
             method: str = "RK45", rtol: float = 1e-8, atol: float = 1e-10,
             max_step_s: float = math.inf, pre_roll_s: float = 0.0) -> Response:
    """Integrate ``system`` under ``drive`` with ``control.input_output_response``.

    Parameters
    ----------
    system
        from :func:`lpv_system` or :func:`extended_system`.
    drive
        the crank (the system's parameter ``crank``) and the valve program (its inputs).
    x0
        the state at the start of the pre-roll, or of the span without one.
    t_eval_s
        the times the response is read at (None: the integrator's own steps).
    t_span_s
        the span integrated (default: the first to the last of ``t_eval_s``).
    method, rtol, atol, max_step_s
        ``solve_ivp``'s method, tolerances and largest step (s).
    pre_roll_s
        integrate this long before the span with the valve held at its first angle and the
        crank at its first speed (the machine settled there), from ``x0``, in the
        integrator's own steps (no largest step).

    Returns
    -------
    Response

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15.
    """
    if t_span_s is None:
        assert t_eval_s is not None
        t_span_s = (float(t_eval_s[0]), float(t_eval_s[-1]))
    t0 = time.perf_counter()
    x = np.asarray(x0, dtype=float)
    if pre_roll_s > 0.0:
        start = t_span_s[0]
        x = _integrate(system, drive, x, np.array([start]), (start - pre_roll_s, start), method,
                       rtol, atol, math.inf, hold=True).x_end
    res = _integrate(system, drive, x, t_eval_s, t_span_s, method, rtol, atol, max_step_s)
    return Response(res.t_s, res.states, res.outputs, res.x_end, time.perf_counter() - t0)


def _integrate(system: control.NonlinearIOSystem, drive: Drive, x0: FArray,
               t_eval: FArray | None, span: tuple[float, float], method: str, rtol: float,
               atol: float, max_step: float, hold: bool = False) -> Response:
    a, b = span
    if system.ninputs == 0:
        timepts, u = np.array([a, b]), np.zeros((0, 2))
    elif hold:
        timepts = np.array([a, b])
        u = np.repeat(np.atleast_2d(np.asarray(drive.valve_deg, float))[:, :1], 2, axis=1)
    else:
        knots = drive.t_knots_s
        assert knots is not None
        timepts = np.concatenate([[a], knots[(knots > a) & (knots < b)], [b]])
        u = drive.valve_at(timepts)
    kwargs: dict[str, Any] = {"rtol": rtol, "atol": atol}
    if math.isfinite(max_step):
        kwargs["max_step"] = max_step
    resp = control.input_output_response(
        system, timepts, u, x0, params={"crank": drive.crank}, evaluation_times=t_eval,
        solve_ivp_method=method, solve_ivp_kwargs=kwargs)
    states = np.asarray(resp.states).reshape(system.nstates, -1)
    outputs = np.asarray(resp.outputs).reshape(system.noutputs, -1)
    return Response(np.asarray(resp.time), states, outputs, states[:, -1], 0.0)


def linear_response(system: control.StateSpace, t_s: FArray, u: FArray) -> Response:
    """A linear time-invariant model's response to the input ``u`` sampled at ``t_s``, from
    rest: ``control.forced_response`` (exact discretisation of the input, linear between the
    samples), the linear case of :func:`simulate`.

    Parameters
    ----------
    system
        a continuous-time ``control.StateSpace`` (one input).
    t_s, u
        the equally spaced times (s) and the input there.

    Returns
    -------
    Response
        the system's outputs and states at ``t_s``.

    References
    ----------
    Kramer (1967), Theoretical Analysis, Eq. 14-15 (the linear model).
    """
    t0 = time.perf_counter()
    resp = control.forced_response(system, t_s, u, return_states=True)
    states = np.asarray(resp.states).reshape(system.nstates, -1)
    outputs = np.asarray(resp.outputs).reshape(system.noutputs, -1)
    return Response(np.asarray(resp.time), states, outputs, states[:, -1],
                    time.perf_counter() - t0)


def revolution_pp(x_beam_in: FArray, samples_per_rev: int) -> FArray:
    """The stroke gauge: ``max - min`` of the beam over each revolution of a trace sampled
    ``samples_per_rev`` times a revolution (uniformly in crank phase, from phase 0), each
    revolution closed with its end sample so that a full period is seen."""
    n_rev = (x_beam_in.shape[0] - 1) // samples_per_rev
    cyc = x_beam_in[: n_rev * samples_per_rev].reshape(n_rev, samples_per_rev)
    ends = x_beam_in[samples_per_rev::samples_per_rev][:n_rev, None]
    full = np.concatenate([cyc, ends], axis=1)
    return np.asarray(full.max(axis=1) - full.min(axis=1), dtype=float)
