"""Compiled march of a contact model that is linear within each contact mode.

A chaotic point of the clearance model (no stable periodic orbit) is integrated for
:data:`shakerctl.solvers.shooting.FALLBACK_CYCLES` crank cycles and read as medians over
cycles, and the shooting integrates whole periods: sequential steps, whose cost in numpy is
the Python overhead of each step.  This kernel runs :func:`shakerctl.solvers.shooting.
integrate`'s algorithm per column in compiled code (numba), for models where
:func:`shakerctl.solvers.affine.is_affine` holds and the crank is the baseline
``u = R sin(wt)``: classical RK4 on the fixed grid ``h = T / N``, mode by mode, a step that
ends in another contact mode cut at the switch (root of the cubic Hermite interpolant of the
boundary distance, Newton from the secant root, bisection where Newton misses) and continued
in the new mode, up to four switches per step.

The equations are not written again here: within contact mode ``m`` the state derivative is
affine in the state and in the crank values, ``x' = A_m x + G_m [u, du/dphi, d2u/dphi2, 1]``,
and :func:`affine_rhs` reads ``A_m`` and ``G_m`` off :func:`shakerctl.solvers.dynamics.rhs`
itself (at unit states and unit crank values), exact up to rounding.  Only the link error
``d = x_b - x_a - u`` and its rate (:func:`shakerctl.solvers.dynamics.link_error`) and the
valve's relative velocity are restated, as the layout's state indices and row.  The kernels
compile with numba's ``error_model="numpy"``: a division by zero gives inf or NaN as in numpy
(the Hermite root's Newton iteration then falls back to bisection; a closed gap meets it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from shakerctl.effects.base import Effect
from shakerctl.solvers.affine import is_affine, mode_jacobians
from shakerctl.solvers.dynamics import FArray, Model, rhs
from shakerctl.solvers.dynamics import warm as warm_rhs


def supported(model: Model) -> bool:
    """Linear within each contact mode, with the baseline sinusoidal crank."""
    return is_affine(model) and type(model.kin).crank is Effect.crank


def affine_rhs(model: Model, omega: FArray) -> tuple[FArray, FArray]:
    """``A`` ``(3, B, n, n)`` and ``G`` ``(3, B, n, 4)`` with ``x' = A[m+1] x + G[m+1] c``,
    ``c = (u, du/dphi, d2u/dphi2, 1)``, from :func:`~shakerctl.solvers.dynamics.rhs`."""
    nst, b = model.n_states, omega.size
    zero = np.zeros(b)
    one = np.ones(b)
    a = mode_jacobians(model, omega)
    g = np.empty((3, b, nst, 4))
    for mi in range(3):
        md = np.full(b, mi - 1, np.int8)
        base, _ = rhs(model, zero, np.zeros((nst, b)), omega, md, (zero, zero, zero))
        for q, cv in enumerate(((one, zero, zero), (zero, one, zero), (zero, zero, one))):
            g[mi, :, :, q] = (rhs(model, zero, np.zeros((nst, b)), omega, md, cv)[0] - base).T
        g[mi, :, :, 3] = base.T
    return a, g


@dataclass(frozen=True)
class Tables:
    """A batch's tables at ``n_steps`` steps per period: ``a`` ``(B, 3, n, n)``, ``g`` ``(B, 3,
    n, 4)`` (:func:`affine_rhs`, mode ``m`` at ``m + 1``) and ``p`` ``(B, 3, n, n)``, the RK4
    step matrices ``I + hA + (hA)^2/2 + (hA)^3/6 + (hA)^4/24`` (``h = T / n_steps``).  Each
    column's are its own: :meth:`take` gives a sub-batch's (the Newton iterations reuse them)."""

    a: FArray
    g: FArray
    p: FArray

    def take(self, ix: NDArray[np.intp]) -> Tables:
        """The tables of the columns ``ix``."""
        return Tables(self.a[ix], self.g[ix], self.p[ix])


def tables(model: Model, omega: FArray, n_steps: int) -> Tables:
    """:class:`Tables` of ``model`` at ``omega`` and ``n_steps``."""
    if not supported(model):
        raise ValueError("the compiled march needs a contact model with a linear damper and "
                         "the sinusoidal crank")
    a, g = affine_rhs(model, omega)
    ha = a * ((2.0 * math.pi / np.asarray(omega, float)) / n_steps)[None, :, None, None]
    eye = np.eye(model.n_states)
    p = eye + ha @ (eye + ha / 2.0 @ (eye + ha / 3.0 @ (eye + ha / 4.0)))
    return Tables(*(np.ascontiguousarray(t.transpose(1, 0, 2, 3)) for t in (a, g, p)))


def integrate(model: Model, omega: FArray, x0: FArray, n_steps: int, cycles: int = 1,
              record: int = 0, tab: Tables | None = None
              ) -> tuple[FArray, FArray, FArray, FArray]:
    """:func:`shakerctl.solvers.shooting.integrate` (grid phase 0, whole periods) compiled:
    ``cycles`` periods from ``x0``, recording the first ``record`` columns at every step;
    returns ``(x_end, x_beam, a_beam, v_rel)`` (``v_rel`` NaN on the constant machine).
    ``tab``: the batch's :func:`tables` at ``n_steps`` (computed here when not given)."""
    if tab is None:
        tab = tables(model, omega, n_steps)
    lay = model.layout
    # a writable copy: a read-only array would compile a kernel of its own
    vrow = np.array(lay.vr_row if model.has_valve else np.zeros(model.n_states), dtype=float)
    x = np.ascontiguousarray(np.asarray(x0, dtype=float).T)
    total = cycles * n_steps
    rx = np.empty((record, total))
    ra = np.empty((record, total))
    rv = np.empty((record, total))
    _march(tab.a, tab.g, np.ascontiguousarray(0.5 * model.gap),
           np.ascontiguousarray(omega, dtype=float), float(model.r), n_steps, total, x,
           model.beam_x, model.beam_v, lay.link, lay.link_va, lay.link_vb, vrow,
           model.has_valve, rx, ra, rv)
    return x.T.copy(), rx, ra, rv


def period_jacobian(model: Model, omega: FArray, x0: FArray, n_steps: int, eps: FArray,
                    tab: Tables | None = None
                    ) -> tuple[FArray, FArray, FArray, FArray, FArray]:
    """One period of :func:`integrate` from ``x0`` recording every column, and the Jacobian
    ``(B, n, n)`` of the period map at ``x0``: returns ``(x_end, x_beam, a_beam, v_rel,
    monodromy)``.  ``tab``: the batch's :func:`tables` (computed here when not given).

    Within a contact mode the RK4 step is affine in the state, its Jacobian the step matrix
    ``I + hA + (hA)^2/2 + (hA)^3/6 + (hA)^4/24``; a step cut at a contact switch adds the
    switch time's dependence on the state (the implicit derivative of the Hermite root; a
    step with several switches by central differences of ``eps``, ``(n, B)``).  The product
    over the period is the derivative of the discrete period map, which finite differences
    of whole periods approximate (to about 1e-4 at steps of 1e-6 of the state's scale,
    measured; this product agrees with central differences of 1e-7 to about 1e-7) at about
    2.5 times the cost.
    """
    if tab is None:
        tab = tables(model, omega, n_steps)
    nst, b = model.n_states, omega.size
    lay = model.layout
    vrow = np.array(lay.vr_row if model.has_valve else np.zeros(nst), dtype=float)  # writable
    x = np.ascontiguousarray(np.asarray(x0, dtype=float).T)
    rx = np.empty((b, n_steps))
    ra = np.empty((b, n_steps))
    rv = np.empty((b, n_steps))
    jac = np.empty((b, nst, nst))
    _period_jacobian(tab.a, tab.g, tab.p, np.ascontiguousarray(0.5 * model.gap),
                     np.ascontiguousarray(omega, dtype=float), float(model.r), n_steps, x,
                     np.ascontiguousarray(np.asarray(eps, float).T), model.beam_x,
                     model.beam_v, lay.link, lay.link_va, lay.link_vb, vrow, model.has_valve,
                     rx, ra, rv, jac)
    return x.T.copy(), rx, ra, rv, jac


def warm() -> None:
    """Compile (or load from numba's cache) the kernel in this process.

    Called before forking workers: a forked worker inherits the compiled kernel, where
    otherwise every worker of every pool would load it again (about 2 s each here).
    """
    warm_rhs()
    n = 4
    z = np.zeros((1, 3, n, n))
    _march(z, np.zeros((1, 3, n, 4)), np.ones(1), np.ones(1), 1.0, 2, 2, np.zeros((1, n)),
           0, 3, 1, 2, 3, np.zeros(n), True, np.empty((1, 2)), np.empty((1, 2)),
           np.empty((1, 2)))
    _period_jacobian(z, np.zeros((1, 3, n, 4)), z, np.ones(1), np.ones(1), 1.0, 2,
                     np.zeros((1, n)), np.ones((1, n)), 0, 3, 1, 2, 3, np.zeros(n), True,
                     np.empty((1, 2)), np.empty((1, 2)), np.empty((1, 2)), np.empty((1, n, n)))


@numba.njit(cache=True, error_model="numpy")
def _deriv(a: FArray, g: FArray, x: FArray, u: float, du: float, d2u: float,
           out: FArray) -> None:
    n = x.size
    for i in range(n):
        s = g[i, 0] * u + g[i, 1] * du + g[i, 2] * d2u + g[i, 3]
        for j in range(n):
            s += a[i, j] * x[j]
        out[i] = s


@numba.njit(cache=True, error_model="numpy")
def _rk4(a: FArray, g: FArray, x: FArray, h: float, r: float, s0: float, c0: float,
         sh: float, ch: float, s1: float, c1: float, out: FArray, k1: FArray,
         w: FArray) -> None:
    """RK4 over ``h`` in one contact mode; ``s*, c*``: sine and cosine of the crank phase at
    the step's start, middle and end; ``w`` scratch ``(4, n)``."""
    n = x.size
    k2, k3, k4, y = w[0], w[1], w[2], w[3]
    _deriv(a, g, x, r * s0, r * c0, -r * s0, k1)
    for i in range(n):
        y[i] = x[i] + 0.5 * h * k1[i]
    _deriv(a, g, y, r * sh, r * ch, -r * sh, k2)
    for i in range(n):
        y[i] = x[i] + 0.5 * h * k2[i]
    _deriv(a, g, y, r * sh, r * ch, -r * sh, k3)
    for i in range(n):
        y[i] = x[i] + h * k3[i]
    _deriv(a, g, y, r * s1, r * c1, -r * s1, k4)
    for i in range(n):
        out[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@numba.njit(cache=True, error_model="numpy")
def _rk4_at(a: FArray, g: FArray, x: FArray, phi: float, hphi: float, h: float, r: float,
            out: FArray, k1: FArray, w: FArray) -> None:
    """:func:`_rk4` from phase ``phi`` over ``hphi = omega h`` (a sub-step off the grid)."""
    _rk4(a, g, x, h, r, math.sin(phi), math.cos(phi), math.sin(phi + 0.5 * hphi),
         math.cos(phi + 0.5 * hphi), math.sin(phi + hphi), math.cos(phi + hphi), out, k1, w)


@numba.njit(cache=True, error_model="numpy")
def _mode(d: float, half: float) -> int:
    return 1 if d > half else (-1 if d < -half else 0)


@numba.njit(cache=True, error_model="numpy")
def _hermite_root(g0: float, g1: float, s0: float, s1: float) -> float:
    """:func:`shakerctl.solvers.shooting._hermite_root` for one interval."""
    ca = 2.0 * g0 + s0 - 2.0 * g1 + s1
    cb = -3.0 * g0 - 2.0 * s0 + 3.0 * g1 - s1
    tau = g0 / (g0 - g1) if g0 != g1 else math.nan
    p = math.nan
    for _ in range(4):
        p = ((ca * tau + cb) * tau + s0) * tau + g0
        dp = (3.0 * ca * tau + 2.0 * cb) * tau + s0
        tau = tau - p / dp
    if not (math.isfinite(tau) and 0.0 <= tau <= 1.0 and abs(p) <= 1e-9 * abs(g0 - g1)):
        lo, hi = 0.0, 1.0
        sg = 1.0 if g0 > 0 else (-1.0 if g0 < 0 else 0.0)
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            pm = ((ca * mid + cb) * mid + s0) * mid + g0
            spm = 1.0 if pm > 0 else (-1.0 if pm < 0 else 0.0)
            if spm == sg:
                lo = mid
            else:
                hi = mid
        tau = 0.5 * (lo + hi)
    return min(max(tau, 0.0), 1.0)


@numba.njit(cache=True, error_model="numpy")
def _cut(a: FArray, g: FArray, half: float, om: float, h: float, r: float, jj: int,
         dphi: float, sn: FArray, cs: FArray, il: int, iva: int, ivb: int, m0: int, m1: int,
         xc: FArray, xn: FArray, xm: FArray, xs: FArray, junk: FArray,
         w: FArray) -> float:  # pragma: no cover - compiled
    """The grid step ``jj`` from ``xc`` (contact mode ``m0``) whose plain RK4 end ``xn`` lies
    in mode ``m1``: cut at the switch (up to four) and continued in the new mode, into
    ``xn`` (``a``, ``g``: the column's ``(3, n, .)`` mode tables).  Returns the cut's share
    ``tau`` of the step when there was one switch, else -1."""
    # the link error and its rate at both ends of the (sub)step
    tt, hh = jj * dphi / om, h
    d0 = xc[il] - r * sn[jj, 0]
    dd0 = xc[ivb] - xc[iva] - r * cs[jj, 0] * om
    d1 = xn[il] - r * sn[jj, 2]
    dd1 = xn[ivb] - xn[iva] - r * cs[jj, 2] * om
    xs[:] = xc
    first = -1.0
    for k in range(4):
        bnd = ((half if m1 > 0 else -half) if m0 == 0 else m0 * half)
        tau = _hermite_root(d0 - bnd, d1 - bnd, dd0 * hh, dd1 * hh)
        if k == 0:
            first = tau
        _rk4_at(a[m0 + 1], g[m0 + 1], xs, om * tt, om * tau * hh, tau * hh, r, xm, junk, w)
        new = (1 if m1 > 0 else -1) if m0 == 0 else 0
        tt = tt + tau * hh
        hh = (1.0 - tau) * hh
        _rk4_at(a[new + 1], g[new + 1], xm, om * tt, om * hh, hh, r, xn, junk, w)
        pe = om * (tt + hh)
        d1 = xn[il] - r * math.sin(pe)
        dd1 = xn[ivb] - xn[iva] - r * math.cos(pe) * om
        m1 = _mode(d1, half)
        if m1 == new:
            return first if k == 0 else -1.0
        pt = om * tt
        d0 = xm[il] - r * math.sin(pt)
        dd0 = xm[ivb] - xm[iva] - r * math.cos(pt) * om
        xs[:] = xm
        m0 = new
    return -1.0


@numba.njit(cache=True, error_model="numpy")
def _step(a: FArray, g: FArray, half: float, om: float, h: float, r: float, jj: int,
          dphi: float, sn: FArray, cs: FArray, il: int, iva: int, ivb: int, xc: FArray,
          xn: FArray, k1: FArray, xm: FArray, xs: FArray, junk: FArray,
          w: FArray) -> None:  # pragma: no cover - compiled
    """One grid step ``jj`` of one column from ``xc`` to ``xn`` (``k1``: the first RK4
    stage), cut at a contact switch (:func:`_cut`)."""
    m0 = _mode(xc[il] - r * sn[jj, 0], half)
    _rk4(a[m0 + 1], g[m0 + 1], xc, h, r, sn[jj, 0], cs[jj, 0], sn[jj, 1], cs[jj, 1],
         sn[jj, 2], cs[jj, 2], xn, k1, w)
    m1 = _mode(xn[il] - r * sn[jj, 2], half)
    if m1 != m0:
        _cut(a, g, half, om, h, r, jj, dphi, sn, cs, il, iva, ivb, m0, m1, xc, xn, xm, xs,
             junk, w)


@numba.njit(cache=True, error_model="numpy")
def _step_matrix(a: FArray, s: float, out: FArray, t: FArray) -> None:  # pragma: no cover
    """``out = I + sA + (sA)^2/2 + (sA)^3/6 + (sA)^4/24``: the RK4 step of ``s`` of
    ``x' = A x + ...`` as a map of the state (Horner; ``t`` scratch)."""
    n = a.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = (1.0 if i == j else 0.0) + 0.25 * s * a[i, j]
    for k in (3.0, 2.0, 1.0):
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for q in range(n):
                    acc += a[i, q] * out[q, j]
                t[i, j] = (1.0 if i == j else 0.0) + (s / k) * acc
        out[:, :] = t


@numba.njit(cache=True, error_model="numpy")
def _cut_jacobian(a: FArray, pm: FArray, half: float, om: float, h: float, r: float, jj: int,
                  dphi: float, sn: FArray, cs: FArray, il: int, iva: int, ivb: int, m0: int,
                  m1: int, tau: float, xc: FArray, xf: FArray, g: FArray, js: FArray,
                  wk: FArray, w: FArray) -> None:  # pragma: no cover - compiled
    """The Jacobian ``js`` of a grid step cut once at ``tau`` (:func:`_cut`) with respect to
    its start ``xc``: ``Phi_new((1 - tau) h) Phi_m0(tau h) + (dx/dtau) grad(tau)``, the
    switch time's gradient from the Hermite root's implicit derivative (``xf``: the uncut
    step's end, whose derivative is the mode's step matrix ``pm``), ``dx/dtau`` by central
    differences in ``tau``; ``wk`` scratch ``(4, n, n)``, ``w`` scratch ``(9, n)``."""
    n = xc.size
    new = (1 if m1 > 0 else -1) if m0 == 0 else 0
    bnd = ((half if m1 > 0 else -half) if m0 == 0 else m0 * half)
    g0 = xc[il] - r * sn[jj, 0] - bnd
    g1 = xf[il] - r * sn[jj, 2] - bnd
    s0 = (xc[ivb] - xc[iva] - r * cs[jj, 0] * om) * h
    s1 = (xf[ivb] - xf[iva] - r * cs[jj, 2] * om) * h
    ca = 2.0 * g0 + s0 - 2.0 * g1 + s1
    cb = -3.0 * g0 - 2.0 * s0 + 3.0 * g1 - s1
    dp = (3.0 * ca * tau + 2.0 * cb) * tau + s0
    t2, t3 = tau * tau, tau * tau * tau
    h00, h10 = 2.0 * t3 - 3.0 * t2 + 1.0, t3 - 2.0 * t2 + tau
    h01, h11 = -2.0 * t3 + 3.0 * t2, t3 - t2
    grad = w[4]
    for j in range(n):
        e = h01 * pm[il, j] + h11 * h * (pm[ivb, j] - pm[iva, j])
        if j == il:
            e += h00
        if j == ivb:
            e += h10 * h
        if j == iva:
            e -= h10 * h
        grad[j] = -e / dp
    # d(end)/d(tau) at fixed start: central differences of the two sub-steps
    dl = 1e-6
    dx = w[5]
    xm, xe, junk = w[6], w[7], w[8]
    phi0 = jj * dphi
    for sg in (1.0, -1.0):
        tq = tau + sg * dl
        _rk4_at(a[m0 + 1], g[m0 + 1], xc, phi0, om * tq * h, tq * h, r, xm, junk, w[:4])
        _rk4_at(a[new + 1], g[new + 1], xm, phi0 + om * tq * h, om * (1.0 - tq) * h,
                (1.0 - tq) * h, r, xe, junk, w[:4])
        for i in range(n):
            dx[i] = xe[i] if sg > 0 else (dx[i] - xe[i]) / (2.0 * dl)
    _step_matrix(a[m0 + 1], tau * h, wk[0], wk[2])
    _step_matrix(a[new + 1], (1.0 - tau) * h, wk[1], wk[2])
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for q in range(n):
                acc += wk[1, i, q] * wk[0, q, j]
            js[i, j] = acc + dx[i] * grad[j]


@numba.njit(cache=True, error_model="numpy")
def _phase_tables(n_steps: int) -> tuple[FArray, FArray]:  # pragma: no cover - compiled
    """The crank's phase at the start, middle and end of every grid step, shared by every
    column (the same expressions as the off-grid sub-steps: phi, phi + h/2, phi + h)."""
    dphi = 2.0 * math.pi / n_steps
    sn = np.empty((n_steps, 3))
    cs = np.empty((n_steps, 3))
    for q in range(n_steps):
        ph = q * dphi
        for o, p in enumerate((ph, ph + 0.5 * dphi, ph + dphi)):
            sn[q, o] = math.sin(p)
            cs[q, o] = math.cos(p)
    return sn, cs


@numba.njit(cache=True, error_model="numpy")
def _record(c: int, i: int, xc: FArray, k1: FArray, bx: int, bv: int, vrow: FArray,
            has_vr: bool, rx: FArray, ra: FArray, rv: FArray) -> None:  # pragma: no cover
    rx[c, i] = xc[bx]
    ra[c, i] = k1[bv]
    if has_vr:
        acc = 0.0
        for j in range(xc.size):
            acc += vrow[j] * xc[j]
        rv[c, i] = acc
    else:
        rv[c, i] = math.nan


@numba.njit(cache=True, error_model="numpy")
def _scratch(n: int) -> tuple[FArray, FArray, FArray, FArray, FArray,
                              FArray]:  # pragma: no cover - compiled
    """Work arrays of one column's steps: ``xn, xm, xs, k1, junk`` ``(n,)`` and ``w``
    ``(4, n)``."""
    return np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty((4, n))


@numba.njit(cache=True, error_model="numpy")
def _march(a: FArray, g: FArray, half_gap: FArray, omega: FArray, r: float, n_steps: int,
           total: int, x: FArray, bx: int, bv: int, il: int, iva: int, ivb: int,
           vrow: FArray, has_vr: bool, rx: FArray, ra: FArray,
           rv: FArray) -> None:  # pragma: no cover - compiled
    b, n = x.shape
    nrec = rx.shape[0]  # the first nrec columns are recorded
    xn, xm, xs, k1, junk, w = _scratch(n)
    dphi = 2.0 * math.pi / n_steps
    sn, cs = _phase_tables(n_steps)
    for c in range(b):
        om = omega[c]
        h = dphi / om
        half = half_gap[c]
        xc = x[c].copy()
        ac, gc = a[c], g[c]
        for i in range(total):
            jj = i % n_steps
            m0 = _mode(xc[il] - r * sn[jj, 0], half)
            _rk4(ac[m0 + 1], gc[m0 + 1], xc, h, r, sn[jj, 0], cs[jj, 0], sn[jj, 1], cs[jj, 1],
                 sn[jj, 2], cs[jj, 2], xn, k1, w)
            if c < nrec:
                _record(c, i, xc, k1, bx, bv, vrow, has_vr, rx, ra, rv)
            m1 = _mode(xn[il] - r * sn[jj, 2], half)
            if m1 != m0:
                _cut(ac, gc, half, om, h, r, jj, dphi, sn, cs, il, iva, ivb, m0, m1, xc, xn, xm,
                     xs, junk, w)
            xc[:] = xn
        x[c] = xc


@numba.njit(cache=True, error_model="numpy")
def _period_jacobian(a: FArray, g: FArray, p: FArray, half_gap: FArray, omega: FArray,
                     r: float, n_steps: int, x: FArray, eps: FArray, bx: int, bv: int, il: int,
                     iva: int, ivb: int, vrow: FArray, has_vr: bool, rx: FArray, ra: FArray,
                     rv: FArray, jac: FArray) -> None:  # pragma: no cover - compiled
    """One period of every column (recorded) and the Jacobian of its period map: the product
    of the steps' Jacobians, ``p`` (the RK4 step matrix of the step's contact mode) where a
    step is not cut, :func:`_cut_jacobian` where it is cut once, central differences of the
    step (steps ``eps``) where it is cut more than once."""
    b, n = x.shape
    xn, xm, xs, k1, junk, w = _scratch(n)
    xp = np.empty(n)
    xq = np.empty(n)
    js = np.empty((n, n))
    tmp = np.empty((n, n))
    xf = np.empty(n)
    wk = np.empty((4, n, n))
    w8 = np.empty((9, n))
    dphi = 2.0 * math.pi / n_steps
    sn, cs = _phase_tables(n_steps)
    for c in range(b):
        ac, gc, pc = a[c], g[c], p[c]
        jm = np.eye(n)  # the Jacobian of the steps so far
        om = omega[c]
        h = dphi / om
        half = half_gap[c]
        xc = x[c].copy()
        for i in range(n_steps):
            m0 = _mode(xc[il] - r * sn[i, 0], half)
            _rk4(ac[m0 + 1], gc[m0 + 1], xc, h, r, sn[i, 0], cs[i, 0], sn[i, 1], cs[i, 1],
                 sn[i, 2], cs[i, 2], xn, k1, w)
            _record(c, i, xc, k1, bx, bv, vrow, has_vr, rx, ra, rv)
            m1 = _mode(xn[il] - r * sn[i, 2], half)
            if m1 == m0:
                js[:, :] = pc[m0 + 1]
            else:
                xf[:] = xn
                tau = _cut(ac, gc, half, om, h, r, i, dphi, sn, cs, il, iva, ivb, m0, m1, xc,
                           xn, xm, xs, junk, w)
                if tau >= 0.0:
                    _cut_jacobian(ac, pc[m0 + 1], half, om, h, r, i, dphi, sn, cs, il, iva,
                                  ivb, m0, m1, tau, xc, xf, gc, js, wk, w8)
                # more than one switch in the step: central differences of the whole step
                for j in range(0 if tau >= 0.0 else n):
                    xp[:] = xc
                    xp[j] += eps[c, j]
                    _step(ac, gc, half, om, h, r, i, dphi, sn, cs, il, iva, ivb, xp, xq, junk,
                          xm, xs, junk, w)
                    for q in range(n):
                        js[q, j] = xq[q]
                    xp[j] = xc[j] - eps[c, j]
                    _step(ac, gc, half, om, h, r, i, dphi, sn, cs, il, iva, ivb, xp, xq, junk,
                          xm, xs, junk, w)
                    for q in range(n):
                        js[q, j] = (js[q, j] - xq[q]) / (2.0 * eps[c, j])
            for q in range(n):
                for j in range(n):
                    acc = 0.0
                    for k in range(n):
                        acc += js[q, k] * jm[k, j]
                    tmp[q, j] = acc
            jm[:, :] = tmp
            xc[:] = xn
        x[c] = xc
        jac[c] = jm
