"""Compiled march of a contact model that is linear within each contact mode.

Why: a chaotic point of the clearance model (an impacting link with no stable periodic orbit)
is integrated for :data:`shakerctl.solvers.shooting.FALLBACK_CYCLES` crank cycles and read as
medians over cycles.  Those ``cycles x N`` steps are sequential, so in numpy their cost is the
Python overhead of each step (about 2 ms per step for any batch size: measured by cProfile, the
24-cycle marches take 36 of the 68 s of a diagnosis of the thesis's file).  This kernel runs the
same algorithm per column in compiled code (numba).

The shooting's periods have the same cost structure, so :func:`shakerctl.solvers.shooting.
integrate` hands them here too.  What :func:`integrate` computes is that function's (whole
periods from grid phase 0, recording the first ``record`` columns) for models where
:func:`shakerctl.solvers.affine.is_affine` holds and the crank is
the baseline ``u = R sin(wt)``: classical RK4 on the fixed grid ``h = T / N``, mode by mode,
with a step that ends in another contact mode cut at the switch (root of the cubic Hermite
interpolant of the boundary distance, Newton from the secant root, bisection where Newton
misses) and continued in the new mode, up to four switches per step.

The equations are not written again here: within contact mode ``m`` the state derivative is
affine in the state and in the crank values, ``x' = A_m x + G_m [u, du/dphi, d2u/dphi2, 1]``,
and :func:`affine_rhs` reads ``A_m`` and ``G_m`` off :func:`shakerctl.solvers.dynamics.rhs`
itself (at unit states and unit crank values), exact up to rounding.  Only the link error
``d = x_b - x_a - u`` and its rate (:func:`shakerctl.solvers.dynamics.link_error`) and the
valve's relative velocity are restated, as the layout's state indices and row and the crank's
first two values.

The kernels compile with numba's ``error_model="numpy"``: a division by zero gives inf or NaN
as in the numpy steps (the Hermite root's Newton iteration then falls back to bisection), not
an exception (a closed gap, ``gap_in = 0``, meets it).
"""

from __future__ import annotations

import math

import numba
import numpy as np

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


def integrate(model: Model, omega: FArray, x0: FArray, n_steps: int, cycles: int = 1,
              record: int = 0) -> tuple[FArray, FArray, FArray, FArray]:
    """:func:`shakerctl.solvers.shooting.integrate` (grid phase 0, whole periods) compiled:
    ``cycles`` periods from ``x0``, recording the first ``record`` columns at every step;
    returns ``(x_end, x_beam, a_beam, v_rel)`` (``v_rel`` NaN on the constant machine)."""
    if not supported(model):
        raise ValueError("the compiled march needs a contact model with a linear damper and "
                         "the sinusoidal crank")
    a, g = affine_rhs(model, omega)
    lay = model.layout
    vrow = np.ascontiguousarray(lay.vr_row if model.has_valve else np.zeros(model.n_states))
    x = np.ascontiguousarray(np.asarray(x0, dtype=float).T)
    total = cycles * n_steps
    rx = np.empty((record, total))
    ra = np.empty((record, total))
    rv = np.empty((record, total))
    _march(np.ascontiguousarray(a.transpose(1, 0, 2, 3)),
           np.ascontiguousarray(g.transpose(1, 0, 2, 3)),
           np.ascontiguousarray(0.5 * model.gap), np.ascontiguousarray(omega, dtype=float),
           float(model.r), n_steps, total, x, model.beam_x, model.beam_v, lay.link,
           lay.link_va, lay.link_vb, vrow, model.has_valve, rx, ra, rv)
    return x.T.copy(), rx, ra, rv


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
def _march(a: FArray, g: FArray, half_gap: FArray, omega: FArray, r: float, n_steps: int,
           total: int, x: FArray, bx: int, bv: int, il: int, iva: int, ivb: int,
           vrow: FArray, has_vr: bool, rx: FArray, ra: FArray,
           rv: FArray) -> None:  # pragma: no cover - compiled
    b, n = x.shape
    nrec = rx.shape[0]  # the first nrec columns are recorded
    xn = np.empty(n)
    xm = np.empty(n)
    k1 = np.empty(n)
    junk = np.empty(n)
    w = np.empty((4, n))
    dphi = 2.0 * math.pi / n_steps
    # the crank's phase at the start, middle and end of every grid step, shared by every
    # column (the same expressions as the off-grid sub-steps: phi, phi + h/2, phi + h)
    sn = np.empty((n_steps, 3))
    cs = np.empty((n_steps, 3))
    for q in range(n_steps):
        ph = q * dphi
        for o, p in enumerate((ph, ph + 0.5 * dphi, ph + dphi)):
            sn[q, o] = math.sin(p)
            cs[q, o] = math.cos(p)
    for c in range(b):
        om = omega[c]
        h = dphi / om
        half = half_gap[c]
        xc = x[c].copy()
        for i in range(total):
            jj = i % n_steps
            phi = jj * dphi
            m0 = _mode(xc[il] - r * sn[jj, 0], half)
            _rk4(a[c, m0 + 1], g[c, m0 + 1], xc, h, r, sn[jj, 0], cs[jj, 0], sn[jj, 1],
                 cs[jj, 1], sn[jj, 2], cs[jj, 2], xn, k1, w)
            if c < nrec:
                rx[c, i] = xc[bx]
                ra[c, i] = k1[bv]
                if has_vr:
                    acc = 0.0
                    for j in range(n):
                        acc += vrow[j] * xc[j]
                    rv[c, i] = acc
                else:
                    rv[c, i] = math.nan
            m1 = _mode(xn[il] - r * sn[jj, 2], half)
            if m1 != m0:
                # the switch: the link error and its rate at both ends of the (sub)step
                tt, hh = phi / om, h
                d0 = xc[il] - r * sn[jj, 0]
                dd0 = xc[ivb] - xc[iva] - r * cs[jj, 0] * om
                d1 = xn[il] - r * sn[jj, 2]
                dd1 = xn[ivb] - xn[iva] - r * cs[jj, 2] * om
                xs = xc.copy()
                for _ in range(4):
                    bnd = ((half if m1 > 0 else -half) if m0 == 0 else m0 * half)
                    tau = _hermite_root(d0 - bnd, d1 - bnd, dd0 * hh, dd1 * hh)
                    _rk4_at(a[c, m0 + 1], g[c, m0 + 1], xs, om * tt, om * tau * hh, tau * hh,
                            r, xm, junk, w)
                    new = (1 if m1 > 0 else -1) if m0 == 0 else 0
                    tt = tt + tau * hh
                    hh = (1.0 - tau) * hh
                    _rk4_at(a[c, new + 1], g[c, new + 1], xm, om * tt, om * hh, hh, r, xn,
                            junk, w)
                    pe = om * (tt + hh)
                    d1 = xn[il] - r * math.sin(pe)
                    dd1 = xn[ivb] - xn[iva] - r * math.cos(pe) * om
                    m1 = _mode(d1, half)
                    if m1 == new:
                        break
                    pt = om * tt
                    d0 = xm[il] - r * math.sin(pt)
                    dd0 = xm[ivb] - xm[iva] - r * math.cos(pt) * om
                    xs[:] = xm
                    m0 = new
            xc[:] = xn
        x[c] = xc
