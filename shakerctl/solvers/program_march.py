"""Compiled time-domain march of a machine under a valve program and a crank speed program.

The schedules, the run-up and the loop's settling integrate the extended equations of motion
(:func:`shakerctl.solvers.dynamics.rhs`) under a moving valve for seconds of crank
revolutions.  For a model that is linear within each contact mode (a linear damper, the
baseline crank ``u = R sin(phi)``; a clearance's contact law is linear in each of its three
modes) whose derivative is affine in the valve coefficient ``c``, every evaluation is

    x' = (A0_m + c(t) A1_m) x + (G0_m + c(t) G1_m) [u, u', u'', 1]

with ``m`` the contact mode, ``A*_m`` and ``G*_m`` read off :func:`rhs` itself at unit states,
unit crank values and two coefficients (exact up to rounding; the affinity in ``c`` is checked
at a third, :func:`supported`), ``c(t)`` the valve table at the program's angle and the crank
``u = R sin(phi)``, ``u' = R w cos(phi)``, ``u'' = -R w^2 sin(phi) + R w' cos(phi)`` of the
speed program :class:`~shakerctl.solvers.drive.SpeedRamp` (``phi``, ``w``, ``w'`` in closed
form).  The march is classical RK4 on a grid through every evaluation time, the valve program's
knots and the ramp's corners, each interval cut into equal steps of at most ``h`` with
``h |lambda| <= STEP_RATE`` for the largest eigenvalue of any mode's matrix over the table's
coefficients (and at most :data:`MAX_STEP_PHASE` of a revolution at the fastest speed).  A step
that ends in another contact mode is cut at the switch (the root of the cubic Hermite
interpolant of the link error's distance to the boundary, as :mod:`.contact_steps` does) and
continued in the new mode, up to four switches a step.

The network's LPV realisation ``x' = (A0 + p A1) x + (B0 + p B1) [u, u']`` (no contact; ``p``
the coefficient or its inverse) has the same form (:func:`lpv_marcher`).  This is the
time-domain simulator's path for both (:func:`shakerctl.solvers.integrators.model_integrator`,
:func:`~shakerctl.solvers.integrators.lpv_integrator`); python-control's
``input_output_response`` integrates every other model and is the reference the march is
tested against (``tests/test_program_march.py``).

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Eq. 14-15.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from shakerctl.effects.base import Effect
from shakerctl.solvers.contact_steps import _hermite_root, _mode
from shakerctl.solvers.drive import Drive, SpeedRamp, ValveTable
from shakerctl.solvers.dynamics import FArray, Model
from shakerctl.solvers.march_jit import affine_rhs

STEP_RATE = 0.25  #: ``h |lambda|`` at most (RK4's local error ~ (h lambda)^5 / 120)
MAX_STEP_PHASE = 2.0 * math.pi / 256  #: a step at most 1/256 revolution at the fastest speed
AFFINE_RTOL = 1e-9  #: the derivative's affinity in the valve coefficient, checked to this


def _mode_tables(model: Model, coeff: float) -> tuple[FArray, FArray]:
    """``A`` ``(B, 3, n, n)`` and ``G`` ``(B, 3, n, 4)`` of ``x' = A[m+1] x + G[m+1] [u, u',
    u'', 1]`` at the valve coefficient ``coeff`` (every point):
    :func:`shakerctl.solvers.march_jit.affine_rhs` at ``omega = 1``, where its crank values
    ``(u, du/dphi, d2u/dphi2)`` are ``u, u', u''``."""
    mod = model.with_coefficient(coeff)
    a, g = affine_rhs(mod, np.ones(int(model.coeff.shape[0])))
    return a.transpose(1, 0, 2, 3), g.transpose(1, 0, 2, 3)


def affine_tables(model: Model) -> tuple[FArray, FArray, FArray, FArray] | None:
    """``(A0, A1, G0, G1)`` with ``A = A0 + c A1``, ``G = G0 + c G1`` in every contact mode
    (read at ``c = 1`` and ``2``), or None when the derivative is not affine in ``c`` (checked
    at ``c = 3`` to :data:`AFFINE_RTOL` of the tables' largest entry) or not finite."""
    with np.errstate(all="ignore"):
        a1, g1 = _mode_tables(model, 1.0)
        a2, g2 = _mode_tables(model, 2.0)
        a3, g3 = _mode_tables(model, 3.0)
    da, dg = a2 - a1, g2 - g1
    a0, g0 = a1 - da, g1 - dg
    tabs = (a0, da, g0, dg)
    if not all(np.all(np.isfinite(t)) for t in tabs):
        return None
    scale = max(float(np.max(np.abs(a3))), float(np.max(np.abs(g3))), 1e-300)
    err = max(float(np.max(np.abs(a0 + 3.0 * da - a3))), float(np.max(np.abs(g0 + 3.0 * dg - g3))))
    return tabs if err <= AFFINE_RTOL * scale else None


def supported(model: Model, table: ValveTable | None, crank: SpeedRamp | tuple[SpeedRamp, ...]
              ) -> bool:
    """Linear within each contact mode (a linear damper or none), the baseline sinusoidal
    crank, one crank for every member, a coefficient that depends on the angle alone, and a
    derivative affine in that coefficient (:func:`affine_tables`)."""
    return prepare(model, table, crank) is not None


def step_bound_s(a0: FArray, a1: FArray, coeffs: FArray) -> float:
    """The largest step (s) with ``h |lambda| <= STEP_RATE`` for every eigenvalue of every
    mode's matrix ``a0 + c a1`` at the coefficients ``coeffs`` (inf for a zero matrix)."""
    lam = 0.0
    for c in np.unique(np.asarray(coeffs, float)):
        lam = max(lam, float(np.max(np.abs(np.linalg.eigvals(a0 + c * a1)))))
    return math.inf if lam == 0.0 else STEP_RATE / lam


@dataclass(frozen=True, eq=False)
class Marcher:
    """A batch of ``B`` members prepared for :meth:`march`: the mode tables ``(B, 3, n, n)``
    and ``(B, 3, n, 4)`` of ``x' = (a0 + c a1) x + (g0 + c g1) [u, u', u'', 1]`` (rows
    ``m + 1`` the contact mode ``m``), the coefficients without a valve program, the valve
    table, the half gaps, the crank throw ``R`` (in), the link's state and its ends' velocity
    states (-1: no contact) and the largest step the eigenvalues allow (:func:`step_bound_s`
    over the table's smallest, median and largest coefficient)."""

    a0: FArray
    a1: FArray
    g0: FArray
    g1: FArray
    fixed_coeff: FArray
    table: ValveTable | None
    half_gap: FArray
    crank_throw_in: float
    link: tuple[int, int, int]
    h_eig_s: float

    @property
    def n_states(self) -> int:
        return int(self.a0.shape[2])

    @property
    def members(self) -> int:
        return int(self.a0.shape[0])

    def march(self, drive: Drive, x0: FArray, t_eval_s: FArray,
              t_start_s: float) -> tuple[FArray, FArray, float]:
        """Integrate from ``x0`` at ``t_start_s`` through the (increasing) times ``t_eval_s``.

        Parameters
        ----------
        drive
            the crank (one :class:`SpeedRamp`) and the valve program (a row a member; with
            no valve table or program, :attr:`fixed_coeff`).
        x0
            the state at ``t_start_s``, ``(n_states * B,)`` (member ``i``'s states
            ``x[i::B]``).
        t_eval_s, t_start_s
            the times the states are recorded at (from ``t_start_s`` on), s.

        Returns
        -------
        states, x_end, seconds
            the states at ``t_eval_s`` ``(n_states * B, n_t)`` (the layout of ``x0``), the
            state at the last time, the wall time (s).

        References
        ----------
        Kramer (1967), Theoretical Analysis, Eq. 14-15.
        """
        t0 = time.perf_counter()
        nst, b, table = self.n_states, self.members, self.table
        crank = drive.crank
        assert isinstance(crank, SpeedRamp)
        if table is None or drive.valve_deg is None or drive.t_knots_s is None:
            knots, angles = np.array([0.0, 1.0]), np.zeros((b, 2))
            tab = np.repeat(self.fixed_coeff[:, None], 2, axis=1)
            step_deg, per_member = 1.0, True
        else:
            knots = np.asarray(drive.t_knots_s, float)
            angles = np.ascontiguousarray(np.broadcast_to(
                np.atleast_2d(np.asarray(drive.valve_deg, float)), (b, knots.size)))
            tab = np.ascontiguousarray(table.values[:1], dtype=float)
            step_deg, per_member = float(table.step_deg), False
        w_max = max(crank.from_rad_s, crank.to_rad_s, 1e-9)
        h_max = min(self.h_eig_s, MAX_STEP_PHASE / w_max)
        t_eval = np.asarray(t_eval_s, float)
        stops = np.concatenate([[t_start_s], t_eval, knots, [0.0, crank.ramp_s]])
        stops = np.unique(stops[(stops >= t_start_s) & (stops <= t_eval[-1])])
        record = np.searchsorted(stops, t_eval).astype(np.int64)
        x = np.ascontiguousarray(np.asarray(x0, float).reshape(nst, b).T)
        out = np.empty((b, nst, t_eval.size))
        il, iva, ivb = self.link
        _march(self.a0, self.a1, self.g0, self.g1, self.half_gap, self.crank_throw_in, il, iva,
               ivb, crank.from_rad_s, crank.to_rad_s, crank.ramp_s, knots, angles, step_deg,
               tab, per_member, stops, record, h_max, x, out)
        states = out.transpose(1, 0, 2).reshape(nst * b, t_eval.size)
        return states, x.T.reshape(-1).copy(), time.perf_counter() - t0


def _coefficients(table: ValveTable | None, fixed: FArray) -> FArray:
    if table is None:
        return np.asarray(fixed, float)
    v = table.values[0]
    return np.array([float(v.min()), float(np.median(v)), float(v.max())])


def prepare(model: Model, table: ValveTable | None, crank: SpeedRamp | tuple[SpeedRamp, ...]
            ) -> Marcher | None:
    """The :class:`Marcher` of a batch ``model`` (:func:`shakerctl.solvers.build.
    build_model`) and ``table`` for drives with cranks like ``crank``, or None when the
    march does not apply (:func:`supported`)."""
    linear_law = not model.has_valve or model.damper.linear or model.damper.is_off()
    if not (linear_law and type(model.kin).crank is Effect.crank
            and isinstance(crank, SpeedRamp)
            and (table is None or table.values.shape[0] == 1)):
        return None
    tabs = affine_tables(model)
    if tabs is None:
        return None
    a0, a1, g0, g1 = (np.ascontiguousarray(t) for t in tabs)
    b = int(model.coeff.shape[0])
    fixed = np.asarray(model.coeff, float)
    coeffs = _coefficients(table, fixed)
    h = min(step_bound_s(a0[c], a1[c], coeffs) for c in range(b))
    lay = model.layout
    half = np.ascontiguousarray(0.5 * np.broadcast_to(model.gap, (b,)), dtype=float)
    return Marcher(a0, a1, g0, g1, fixed, table, half, float(model.r),
                   (lay.link, lay.link_va, lay.link_vb), h)


def lpv_marcher(a0: FArray, a1: FArray, b0: FArray, b1: FArray, crank_throw_in: float,
                table: ValveTable | None, members: int) -> Marcher:
    """The :class:`Marcher` of an LPV realisation ``x' = (a0 + p a1) x + (b0 + p b1) [u, u']``
    (``u = R sin(phi)``, :class:`shakerctl.solvers.timedomain.LpvEquations`; ``p`` from
    ``table``, 0 without one), ``members`` copies, no contact."""
    n = a0.shape[0]
    g0 = np.zeros((n, 4))
    g1 = np.zeros((n, 4))
    g0[:, :2], g1[:, :2] = b0, b1

    def tile(m: FArray) -> FArray:
        return np.ascontiguousarray(np.broadcast_to(m, (members, 3, *m.shape)))

    fixed = np.zeros(members)
    h = step_bound_s(np.asarray(a0, float), np.asarray(a1, float), _coefficients(table, fixed))
    return Marcher(tile(np.asarray(a0, float)), tile(np.asarray(a1, float)), tile(g0),
                   tile(g1), fixed, table, np.full(members, math.inf), float(crank_throw_in),
                   (-1, -1, -1), h)


@numba.njit(cache=True, error_model="numpy")
def _crank(t: float, w0: float, w1: float, t_r: float, r: float,
           cu: FArray) -> None:  # pragma: no cover - compiled
    """``cu = (u, u', u'', 1)`` of the speed ramp at ``t`` (:meth:`SpeedRamp.at`)."""
    if t <= 0.0:
        phi, w, wd = w0 * t, w0, 0.0
    else:
        a = (w1 - w0) / t_r if t_r > 0.0 else 0.0
        if t < t_r:
            phi, w, wd = w0 * t + 0.5 * a * t * t, w0 + a * t, a
        else:
            phi, w, wd = w0 * t_r + 0.5 * a * t_r * t_r + w1 * (t - t_r), w1, 0.0
    s, c = math.sin(phi), math.cos(phi)
    cu[0] = r * s
    cu[1] = r * w * c
    cu[2] = -r * w * w * s + r * wd * c
    cu[3] = 1.0


@numba.njit(cache=True, error_model="numpy")
def _coeff(t: float, knots: FArray, row: FArray, step_deg: float, tab: FArray,
           member: int, per_member: bool) -> float:  # pragma: no cover - compiled
    """The valve coefficient at ``t``: the program's angle (piecewise linear, held outside
    the knots) through the table (linear, held outside it)."""
    if per_member:
        return tab[member, 0]
    nk = knots.size
    if t <= knots[0]:
        th = row[0]
    elif t >= knots[nk - 1]:
        th = row[nk - 1]
    else:
        k = np.searchsorted(knots, t, side="right") - 1
        th = row[k] + (row[k + 1] - row[k]) * (t - knots[k]) / (knots[k + 1] - knots[k])
    top = tab.shape[1] - 1 - 1e-9
    pos = min(max(th / step_deg, 0.0), top)
    i = int(pos)
    return tab[0, i] + (tab[0, i + 1] - tab[0, i]) * (pos - i)


@numba.njit(cache=True, error_model="numpy")
def _deriv(a0: FArray, a1: FArray, g0: FArray, g1: FArray, c: float, x: FArray, cu: FArray,
           out: FArray) -> None:  # pragma: no cover - compiled
    n = x.size
    for i in range(n):
        s = 0.0
        for q in range(4):
            s += (g0[i, q] + c * g1[i, q]) * cu[q]
        for j in range(n):
            s += (a0[i, j] + c * a1[i, j]) * x[j]
        out[i] = s


@numba.njit(cache=True, error_model="numpy")
def _rk4(a0: FArray, a1: FArray, g0: FArray, g1: FArray, x: FArray, t: float, h: float,
         w0: float, w1: float, t_r: float, r: float, knots: FArray, row: FArray,
         step_deg: float, tab: FArray, member: int, per_member: bool, out: FArray,
         k: FArray, cu: FArray) -> None:  # pragma: no cover - compiled
    """One RK4 step of ``h`` from ``(t, x)`` in one contact mode into ``out`` (``k`` scratch
    ``(5, n)``)."""
    n = x.size
    k1, k2, k3, k4, y = k[0], k[1], k[2], k[3], k[4]
    _crank(t, w0, w1, t_r, r, cu)
    _deriv(a0, a1, g0, g1, _coeff(t, knots, row, step_deg, tab, member, per_member), x, cu, k1)
    th = t + 0.5 * h
    _crank(th, w0, w1, t_r, r, cu)
    ch = _coeff(th, knots, row, step_deg, tab, member, per_member)
    for i in range(n):
        y[i] = x[i] + 0.5 * h * k1[i]
    _deriv(a0, a1, g0, g1, ch, y, cu, k2)
    for i in range(n):
        y[i] = x[i] + 0.5 * h * k2[i]
    _deriv(a0, a1, g0, g1, ch, y, cu, k3)
    _crank(t + h, w0, w1, t_r, r, cu)
    for i in range(n):
        y[i] = x[i] + h * k3[i]
    _deriv(a0, a1, g0, g1, _coeff(t + h, knots, row, step_deg, tab, member, per_member), y,
           cu, k4)
    for i in range(n):
        out[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@numba.njit(cache=True, error_model="numpy")
def _link(x: FArray, t: float, il: int, iva: int, ivb: int, w0: float, w1: float, t_r: float,
          r: float, cu: FArray) -> tuple[float, float]:  # pragma: no cover - compiled
    """The link error ``d = x_link - u`` and its rate."""
    _crank(t, w0, w1, t_r, r, cu)
    return x[il] - cu[0], x[ivb] - x[iva] - cu[1]


@numba.njit(cache=True, error_model="numpy")
def _march(a0: FArray, a1: FArray, g0: FArray, g1: FArray, half_gap: FArray, r: float, il: int,
           iva: int, ivb: int, w0: float, w1: float, t_r: float, knots: FArray,
           angles: FArray, step_deg: float, tab: FArray, per_member: bool, stops: FArray,
           record: NDArray[np.int64], h_max: float, x: FArray,
           out: FArray) -> None:  # pragma: no cover - compiled
    b, n = x.shape
    k = np.empty((5, n))
    cu = np.empty(4)
    xn, xm, xs = np.empty(n), np.empty(n), np.empty(n)
    contact = il >= 0
    for c in range(b):
        xc = x[c].copy()
        row = angles[c]
        half = half_gap[c]
        rec = 0
        while rec < record.size and record[rec] == 0:
            out[c, :, rec] = xc
            rec += 1
        for s in range(stops.size - 1):
            span = stops[s + 1] - stops[s]
            n_sub = max(1, int(math.ceil(span / h_max)))
            h = span / n_sub
            for j in range(n_sub):
                t = stops[s] + j * h
                m0 = 0
                if contact:
                    m0 = _mode(_link(xc, t, il, iva, ivb, w0, w1, t_r, r, cu)[0], half)
                _rk4(a0[c, m0 + 1], a1[c, m0 + 1], g0[c, m0 + 1], g1[c, m0 + 1], xc, t, h, w0,
                     w1, t_r, r, knots, row, step_deg, tab, c, per_member, xn, k, cu)
                if contact:
                    d1, dd1 = _link(xn, t + h, il, iva, ivb, w0, w1, t_r, r, cu)
                    m1 = _mode(d1, half)
                    if m1 != m0:
                        # cut at the switch (up to four) and continue in the new mode
                        d0, dd0 = _link(xc, t, il, iva, ivb, w0, w1, t_r, r, cu)
                        xs[:] = xc
                        tt, hh = t, h
                        for _ in range(4):
                            bnd = (half if m1 > 0 else -half) if m0 == 0 else m0 * half
                            tau = _hermite_root(d0 - bnd, d1 - bnd, dd0 * hh, dd1 * hh)
                            _rk4(a0[c, m0 + 1], a1[c, m0 + 1], g0[c, m0 + 1], g1[c, m0 + 1],
                                 xs, tt, tau * hh, w0, w1, t_r, r, knots, row, step_deg, tab,
                                 c, per_member, xm, k, cu)
                            new = (1 if m1 > 0 else -1) if m0 == 0 else 0
                            tt = tt + tau * hh
                            hh = (1.0 - tau) * hh
                            _rk4(a0[c, new + 1], a1[c, new + 1], g0[c, new + 1],
                                 g1[c, new + 1], xm, tt, hh, w0, w1, t_r, r, knots, row,
                                 step_deg, tab, c, per_member, xn, k, cu)
                            d1, dd1 = _link(xn, tt + hh, il, iva, ivb, w0, w1, t_r, r, cu)
                            m1 = _mode(d1, half)
                            if m1 == new:
                                break
                            d0, dd0 = _link(xm, tt, il, iva, ivb, w0, w1, t_r, r, cu)
                            xs[:] = xm
                            m0 = new
                xc[:] = xn
            while rec < record.size and record[rec] == s + 1:
                out[c, :, rec] = xc
                rec += 1
        x[c] = xc


def warm() -> None:
    """Compile (or load from numba's cache) the kernel in this process."""
    n = 2
    z = np.zeros((1, 3, n, n))
    gz = np.zeros((1, 3, n, 4))
    _march(z, z, gz, gz, np.ones(1), 1.0, 0, 1, 1, 1.0, 1.0, 0.0, np.array([0.0, 1.0]),
           np.zeros((1, 2)), 1.0, np.ones((1, 2)), False, np.array([0.0, 0.5]),
           np.array([1], dtype=np.int64), 0.25, np.zeros((1, n)), np.empty((1, n, 1)))
