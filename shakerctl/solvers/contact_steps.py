"""Compiled steps of a contact model that is linear within each contact mode.

The primitives of :mod:`.march_jit`'s kernels, per column: classical RK4 in one contact mode
(:func:`_rk4`; the mode's ``A`` and ``G`` from :func:`.march_jit.affine_rhs`) for the sub-steps
of a step cut at a contact switch (:func:`_cut`: root of the cubic Hermite interpolant of the
boundary distance), the step's Jacobian at a cut, and the powers of a mode's step matrix that
carry the Jacobian over a run of uncut steps in one mode (:func:`_run_jacobian`); the uncut
grid step as its affine map (:func:`_affine_step`).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from shakerctl.solvers.dynamics import FArray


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
def _record(c: int, i: int, xc: FArray, a_b: float, bx: int, vrow: FArray, has_vr: bool,
            rx: FArray, ra: FArray, rv: FArray) -> None:  # pragma: no cover - compiled
    """Record step ``i`` of column ``c``: the beam's displacement, its acceleration ``a_b``
    (the first RK4 stage's row) and the valve's relative velocity (NaN without a valve)."""
    rx[c, i] = xc[bx]
    ra[c, i] = a_b
    if has_vr:
        acc = 0.0
        for j in range(xc.size):
            acc += vrow[j] * xc[j]
        rv[c, i] = acc
    else:
        rv[c, i] = math.nan


@numba.njit(cache=True, error_model="numpy")
def _scratch(n: int) -> tuple[FArray, FArray, FArray, FArray,
                              FArray]:  # pragma: no cover - compiled
    """Work arrays of one column's steps: ``xn, xm, xs, junk`` ``(n,)`` and ``w`` ``(4, n)``."""
    return np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty((4, n))


@numba.njit(cache=True, error_model="numpy")
def _deriv_row(a: FArray, g: FArray, x: FArray, u: float, du: float, d2u: float,
               i: int) -> float:  # pragma: no cover - compiled
    """Row ``i`` of :func:`_deriv` (the same operations in the same order)."""
    s = g[i, 0] * u + g[i, 1] * du + g[i, 2] * d2u + g[i, 3]
    for j in range(x.size):
        s += a[i, j] * x[j]
    return s


@numba.njit(cache=True, error_model="numpy", inline="always")
def _affine_step(p: FArray, f: FArray, mi: int, jj: int, sn: FArray, cs: FArray, x: FArray,
                 out: FArray) -> None:  # pragma: no cover - compiled
    """The RK4 grid step ``jj`` in contact mode ``mi - 1`` as its affine map, ``out = P x + F
    s`` (``p``, ``f``: the column's :class:`.march_jit.Tables` rows; ``s``: the crank's sines
    and cosines at the step's nodes and 1).  Indexed, not sliced, and inlined: the kernels
    take it at every step."""
    n = x.size
    for q in range(n):
        acc = (f[mi, q, 6] + f[mi, q, 0] * sn[jj, 0] + f[mi, q, 1] * cs[jj, 0]
               + f[mi, q, 2] * sn[jj, 1] + f[mi, q, 3] * cs[jj, 1]
               + f[mi, q, 4] * sn[jj, 2] + f[mi, q, 5] * cs[jj, 2])
        for j in range(n):
            acc += p[mi, q, j] * x[j]
        out[q] = acc


@numba.njit(cache=True, error_model="numpy")
def _matmul_into(left: FArray, right: FArray, out: FArray) -> None:  # pragma: no cover
    """``out = left @ right`` (square, ``out`` distinct from both)."""
    n = left.shape[0]
    for q in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += left[q, k] * right[k, j]
            out[q, j] = acc


@numba.njit(cache=True, error_model="numpy")
def _run_jacobian(p: FArray, mi: int, k: int, pw: FArray, pw_have: NDArray[np.int64],
                  jm: FArray, tmp: FArray) -> None:  # pragma: no cover - compiled
    """``jm = P^k jm`` for a run of ``k`` uncut grid steps in contact mode ``mi - 1`` (``P =
    p[mi]``): by the binary powers ``pw[mi, e] = P^(2^e)``, squared on first use
    (``pw_have[mi]`` of them known), one product per set bit of ``k``."""
    e = 0
    while k > 0:
        if pw_have[mi] <= e:
            if e == 0:
                pw[mi, 0] = p[mi]
            else:
                _matmul_into(pw[mi, e - 1], pw[mi, e - 1], pw[mi, e])
            pw_have[mi] = e + 1
        if k & 1:
            _matmul_into(pw[mi, e], jm, tmp)
            jm[:, :] = tmp
        k >>= 1
        e += 1
