"""The run-up planner of :mod:`.runup`: the swept envelope and its sequential convex program.

See :mod:`.runup` for the model (``x = Im(Q e^{j phi(t)})``, exact for a time-varying crank
speed and valve coefficient) and the second-order cone program solved at each iteration.

References
----------
Affeldt, H. A., Brown, G. K. & Gerrish, J. B. (1989). J. agric. Engng Res. 44 (start-up and
shut-down displacements of a trunk shaker on cherry trees).
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.schedule.envelope import damping_and_slope, expm_batch
from shakerctl.analyses.schedule.realisation import Realisation
from shakerctl.analyses.schedule.simulate import SpeedRamp
from shakerctl.model.params import ValveParams

FArray = NDArray[np.float64]

PLAN_MARGIN = 0.01  #: the planner aims 1 % under the limit
PENALTY = 1e3  #: weight of the limit's excess in the merit
MU_SMOOTH = 1e-3
SCREEN = 0.5  #: cone constraints on the steps with 2|X| above this share of the limit or peak
MAX_ITER = 25


@dataclass(frozen=True)
class SweptRun:
    """The swept envelope's beam amplitude ``X`` at the steps and its Jacobian in the knots."""

    t_s: FArray
    x_beam: NDArray[np.complex128]
    jac: NDArray[np.complex128] | None

    @property
    def pp_in(self) -> FArray:
        return np.asarray(2.0 * np.abs(self.x_beam))


def swept_envelope(real: Realisation, valve: ValveParams, crank: SpeedRamp, h: float,
                   theta: FArray, substeps: int, with_jac: bool = False) -> SweptRun:
    """The swept envelope of the module docstring for the piecewise-linear angles ``theta``.

    Parameters
    ----------
    real, valve, crank
        the realisation, the valve law and the crank's speed ramp.
    h, theta
        knot spacing (s) and the angles (deg) at the knots ``k h``.
    substeps
        envelope steps per knot interval (``C`` and ``w`` held at each one's midpoint).
    with_jac
        also ``dX / dtheta`` (forward sensitivities, finite differences in ``C`` per step).
    """
    n = theta.shape[0] - 1
    m = max(int(substeps), 1)
    frac = (np.arange(m) + 0.5) / m
    th_sub = (theta[:-1, None] * (1.0 - frac) + theta[1:, None] * frac).ravel()
    t_mid = ((np.arange(n)[:, None] + frac) * h).ravel()
    w_mid = crank.speed(t_mid)
    hs = h / m
    r = real.crank_throw_in
    ns = real.n_states
    eye = np.eye(ns)

    def maps(c: FArray) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
        a, b = real.matrices(c)
        bu = b[..., 0] * r + b[..., 1] * (1j * w_mid * r)[:, None]
        aug = np.zeros((c.shape[0], ns + 1, ns + 1), dtype=complex)
        aug[:, :ns, :ns] = (a - 1j * w_mid[:, None, None] * eye) * hs
        aug[:, :ns, ns] = bu * hs
        e = expm_batch(aug)
        return e[:, :ns, :ns], e[:, :ns, ns]

    def start(c: float) -> NDArray[np.complex128]:
        a, b = real.matrices(np.asarray(c))
        w0 = crank.from_rad_s
        return np.asarray(np.linalg.solve(1j * w0 * eye - a, b @ np.array([r, 1j * w0 * r])))

    c_sub, dc_sub = damping_and_slope(th_sub, valve)
    c0, dc0 = (float(v) for v in damping_and_slope(theta[0], valve))
    phi, gam = maps(c_sub)
    steps = n * m
    qs = np.empty((steps + 1, ns), dtype=complex)
    qs[0] = start(c0)
    for k in range(steps):
        qs[k + 1] = phi[k] @ qs[k] + gam[k]
    x = np.asarray(qs @ real.out + real.feed * r, dtype=complex)
    t = np.arange(steps + 1) * hs
    if not with_jac:
        return SweptRun(t, x, None)
    eps = 1e-6 * np.maximum(c_sub, 1.0)
    phi_p, gam_p = maps(c_sub + eps)
    g = ((phi_p - phi) @ qs[:-1, :, None])[..., 0] + (gam_p - gam)
    g = g / eps[:, None] * dc_sub[:, None]
    e0 = 1e-6 * max(c0, 1.0)
    sens = np.zeros((ns, n + 1), dtype=complex)
    sens[:, 0] = (start(c0 + e0) - qs[0]) / e0 * dc0
    jac = np.zeros((steps + 1, n + 1), dtype=complex)
    jac[0] = real.out @ sens
    w_lo, w_hi = np.tile(1.0 - frac, n), np.tile(frac, n)
    for k in range(steps):
        knot = k // m
        cols = knot + 2
        sens[:, :cols] = phi[k] @ sens[:, :cols]
        sens[:, knot] += w_lo[k] * g[k]
        sens[:, knot + 1] += w_hi[k] * g[k]
        jac[k + 1, :cols] = real.out @ sens[:, :cols]
    return SweptRun(t, x, jac)


@dataclass(frozen=True)
class Plan:
    theta: FArray
    predicted_peak_pp_in: float
    iterations: int
    status: str


def _merit(run: SweptRun, theta: FArray, target: float, ref: float, span: float) -> float:
    peak = float(np.max(run.pp_in))
    dev = float(np.mean(((theta - ref) / span) ** 2))
    d2 = np.diff(theta, 2) / span
    return PENALTY * max(peak / target - 1.0, 0.0) + dev + MU_SMOOTH * float(
        np.sum(d2**2) if d2.size else 0.0)


def plan_program(real: Realisation, valve: ValveParams, crank: SpeedRamp, h: float,
                 n_knots: int, substeps: int, limit_in: float, rate_deg_s: float,
                 theta_op: float, fixed: NDArray[np.bool_], solver: str = "CLARABEL",
                 max_iter: int = MAX_ITER,
                 weight: FArray | None = None, start: FArray | None = None) -> Plan:
    """The sequential convex program of the module docstring.

    ``fixed``: the knots held at the operating setting ``theta_op`` (at the operating speed).
    Starts from ``start``, by default the open valve wherever it is free (the smallest stroke
    at every speed below the fixed point), slewed into the operating setting.  ``weight``
    (one factor per envelope step, default 1) scales the bound ``2 |X|``: the correction of
    the envelope towards a model it does not carry (:func:`correction`).
    """
    span = float(valve.closed_deg)
    step = rate_deg_s * h
    target = limit_in * (1.0 - PLAN_MARGIN)
    first = np.where(fixed, theta_op, 0.0) if start is None else np.asarray(start, float)
    theta = _slew(first, fixed, step, theta_op)

    def envelope(th: FArray) -> SweptRun:
        run = swept_envelope(real, valve, crank, h, th, substeps, with_jac=True)
        if weight is None:
            return run
        assert run.jac is not None
        return SweptRun(run.t_s, run.x_beam * weight, run.jac * weight[:, None])

    run = envelope(theta)
    merit = _merit(run, theta, target, theta_op, span)
    delta = 20.0
    status, it = "optimal", 0
    for it in range(1, max_iter + 1):  # noqa: B007
        assert run.jac is not None
        pp = run.pp_in
        keep = np.flatnonzero(pp >= SCREEN * min(target, float(pp.max())))
        jr, ji = run.jac[keep].real, run.jac[keep].imag
        cr = run.x_beam[keep].real - jr @ theta
        ci = run.x_beam[keep].imag - ji @ theta
        th = cp.Variable(n_knots)
        s = cp.Variable()
        dev = cp.sum_squares((th - theta_op) / span) / n_knots
        obj = PENALTY * cp.pos(s / target - 1.0) + dev
        if n_knots > 2:
            obj = obj + MU_SMOOTH * cp.sum_squares(cp.diff(th, 2) / span)
        cons = [cp.SOC(cp.hstack([s / 2.0] * keep.size) if keep.size > 1 else s / 2.0,
                       cp.vstack([jr @ th + cr, ji @ th + ci]), axis=0),
                th >= 0.0, th <= span, cp.abs(cp.diff(th)) <= step,
                cp.abs(th - theta) <= delta]
        if np.any(fixed):
            cons.append(th[np.flatnonzero(fixed)] == theta_op)
        prob = cp.Problem(cp.Minimize(obj), cons)
        try:
            with warnings.catch_warnings():  # an inaccurate solution shows in prob.status
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=solver)
        except cp.error.SolverError:
            status = "solver_error"
            break
        if th.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
            status = str(prob.status)
            break
        cand = _slew(np.clip(np.asarray(th.value, dtype=float), 0.0, span), fixed, step,
                     theta_op)
        new = envelope(cand)
        new_merit = _merit(new, cand, target, theta_op, span)
        if new_merit < merit:
            old = merit
            theta, run, merit = cand, new, new_merit
            delta = min(2.0 * delta, span)
            if old - merit < 1e-4 * old:
                break
        else:
            delta /= 4.0
            if delta < 1e-2:
                break
    return Plan(theta, float(np.max(run.pp_in)), it, status)


def _slew(theta: FArray, fixed: NDArray[np.bool_], step: float,
          theta_op: float | None = None) -> FArray:
    """Impose the slew limit exactly, keeping the fixed knots: clip forward from the first
    knot and backward from the fixed ones (the fixed knots are at one end of the run)."""
    out = theta.astype(float).copy()
    if theta_op is not None:
        out[fixed] = theta_op
    n = out.shape[0]
    for k in range(1, n):
        if not fixed[k]:
            out[k] = out[k - 1] + np.clip(out[k] - out[k - 1], -step, step)
    for k in range(n - 2, -1, -1):
        if not fixed[k]:
            out[k] = out[k + 1] + np.clip(out[k] - out[k + 1], -step, step)
    for k in range(1, n):
        if not fixed[k]:
            out[k] = out[k - 1] + np.clip(out[k] - out[k - 1], -step, step)
    return out


def correction(run: SweptRun, crank: SpeedRamp, pp_in: FArray, rev_mid_s: FArray) -> FArray:
    """Per envelope step of ``run`` (unweighted): a model's stroke per revolution ``pp_in``
    (at the revolutions' mid times) over the envelope's bound, the largest ``2 |X|`` of that
    revolution, interpolated between the revolutions and kept within [1/4, 4]."""
    n_rev = pp_in.shape[0]
    edges = crank.time_at_phase(2.0 * np.pi * np.arange(n_rev + 1, dtype=float))
    rev = np.clip(np.searchsorted(edges, run.t_s, side="right") - 1, 0, n_rev - 1)
    bound = np.zeros(n_rev)
    np.maximum.at(bound, rev, run.pp_in)
    ratio = np.where(bound > 0, pp_in / np.where(bound > 0, bound, 1.0), 1.0)
    return np.clip(np.interp(run.t_s, rev_mid_s, ratio), 0.25, 4.0)
