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
in the new mode, up to four switches per step.  Within a mode the RK4 grid step is an affine
map of the state, ``x -> P_m x + F_m s_j`` (:class:`Tables`; ``s_j`` the crank's sines and
cosines at the step's nodes), as in the numpy reference's steps (:mod:`.affine`): the same
step, one matrix-vector product instead of four derivative evaluations.  The period map's
Jacobian multiplies the steps' Jacobians, a run of ``k`` uncut steps in one mode as ``P_m^k``
from the binary powers of ``P_m``.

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
from shakerctl.solvers.contact_steps import (
    _affine_step,
    _cut,
    _cut_jacobian,
    _deriv_row,
    _matmul_into,
    _mode,
    _phase_tables,
    _record,
    _run_jacobian,
    _scratch,
    _step,
)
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
    n, 4)`` (:func:`affine_rhs`, mode ``m`` at ``m + 1``), ``p`` ``(B, 3, n, n)``, the RK4
    step matrices ``I + hA + (hA)^2/2 + (hA)^3/6 + (hA)^4/24`` (``h = T / n_steps``), and
    ``f`` ``(B, 3, n, 7)``, the step's response to the crank: the grid step from ``x`` is
    ``p x + f s`` with ``s = (sin, cos)`` of the crank phase at the step's start, middle and
    end, and 1 (:func:`step_input`).  Each column's are its own: :meth:`take` gives a
    sub-batch's (the Newton iterations reuse them)."""

    a: FArray
    g: FArray
    p: FArray
    f: FArray

    def take(self, ix: NDArray[np.intp]) -> Tables:
        """The tables of the columns ``ix``."""
        return Tables(self.a[ix], self.g[ix], self.p[ix], self.f[ix])


def step_input(ha: FArray, g: FArray, h: FArray, r: float) -> FArray:
    """The RK4 step's response to the crank, ``(..., n, 7)``: ``ha = h A`` ``(..., n, n)``,
    ``g`` ``(..., n, 4)`` (:func:`affine_rhs`), ``h`` the step broadcasting to ``(...)``,
    ``r`` the crank throw.

    RK4 is linear in the state and the forcing together, so for ``x' = A x + b(t)`` its step
    is ``P x + W_0 b_0 + W_h b_h + W_1 b_1`` (``b`` at the step's start, middle and end) with
    ``W_0 = h/6 (I + hA + (hA)^2/2 + (hA)^3/4)``, ``W_h = h/6 (4 I + 2 hA + (hA)^2/2)`` and
    ``W_1 = h/6 I`` (the four stages expanded).  The crank's forcing is ``b(phi) = S sin phi +
    C cos phi + K``, ``S = r (G_u - G_u'')``, ``C = r G_u'``, ``K = G_1`` (``u = r sin phi``).
    """
    eye = np.eye(ha.shape[-1])
    hh = np.asarray(h, float)[..., None, None] / 6.0
    a2 = ha @ ha
    w0 = hh * (eye + ha + a2 / 2.0 + a2 @ ha / 4.0)
    wh = hh * (4.0 * eye + 2.0 * ha + a2 / 2.0)
    w1 = hh * eye
    sv = r * (g[..., 0] - g[..., 2])
    cv = r * g[..., 1]
    kv = g[..., 3]
    cols = [w @ v[..., None] for w in (w0, wh, w1) for v in (sv, cv)]
    cols.append((w0 + wh + w1) @ kv[..., None])
    return np.concatenate(cols, axis=-1)


def tables(model: Model, omega: FArray, n_steps: int) -> Tables:
    """:class:`Tables` of ``model`` at ``omega`` and ``n_steps``."""
    if not supported(model):
        raise ValueError("the compiled march needs a contact model with a linear damper and "
                         "the sinusoidal crank")
    a, g = affine_rhs(model, omega)
    h = (2.0 * math.pi / np.asarray(omega, float)) / n_steps
    ha = a * h[None, :, None, None]
    eye = np.eye(model.n_states)
    p = eye + ha @ (eye + ha / 2.0 @ (eye + ha / 3.0 @ (eye + ha / 4.0)))
    f = step_input(ha, g, h[None, :], float(model.r))
    return Tables(*(np.ascontiguousarray(t.transpose(1, 0, 2, 3)) for t in (a, g, p, f)))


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
    _march(tab.a, tab.g, tab.p, tab.f, np.ascontiguousarray(0.5 * model.gap),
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
    _period_jacobian(tab.a, tab.g, tab.p, tab.f, np.ascontiguousarray(0.5 * model.gap),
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
    f = np.zeros((1, 3, n, 7))
    _march(z, np.zeros((1, 3, n, 4)), z, f, np.ones(1), np.ones(1), 1.0, 2, 2,
           np.zeros((1, n)), 0, 3, 1, 2, 3, np.zeros(n), True, np.empty((1, 2)),
           np.empty((1, 2)), np.empty((1, 2)))
    _period_jacobian(z, np.zeros((1, 3, n, 4)), z, f, np.ones(1), np.ones(1), 1.0, 2,
                     np.zeros((1, n)), np.ones((1, n)), 0, 3, 1, 2, 3, np.zeros(n), True,
                     np.empty((1, 2)), np.empty((1, 2)), np.empty((1, 2)), np.empty((1, n, n)))


@numba.njit(cache=True, error_model="numpy")
def _march(a: FArray, g: FArray, p: FArray, f: FArray, half_gap: FArray, omega: FArray,
           r: float, n_steps: int, total: int, x: FArray, bx: int, bv: int, il: int,
           iva: int, ivb: int, vrow: FArray, has_vr: bool, rx: FArray, ra: FArray,
           rv: FArray) -> None:  # pragma: no cover - compiled
    b, n = x.shape
    nrec = rx.shape[0]  # the first nrec columns are recorded
    xn, xm, xs, junk, w = _scratch(n)
    dphi = 2.0 * math.pi / n_steps
    sn, cs = _phase_tables(n_steps)
    for c in range(b):
        om = omega[c]
        h = dphi / om
        half = half_gap[c]
        xc = x[c].copy()
        ac, gc, pc, fc = a[c], g[c], p[c], f[c]
        for i in range(total):
            jj = i % n_steps
            m0 = _mode(xc[il] - r * sn[jj, 0], half)
            mi = m0 + 1
            _affine_step(pc, fc, mi, jj, sn, cs, xc, xn)
            if c < nrec:
                _record(c, i, xc, _deriv_row(ac[mi], gc[mi], xc, r * sn[jj, 0],
                                             r * cs[jj, 0], -r * sn[jj, 0], bv),
                        bx, vrow, has_vr, rx, ra, rv)
            m1 = _mode(xn[il] - r * sn[jj, 2], half)
            if m1 != m0:
                _cut(ac, gc, half, om, h, r, jj, dphi, sn, cs, il, iva, ivb, m0, m1, xc, xn, xm,
                     xs, junk, w)
            xc[:] = xn
        x[c] = xc


@numba.njit(cache=True, error_model="numpy")
def _period_jacobian(a: FArray, g: FArray, p: FArray, f: FArray, half_gap: FArray,
                     omega: FArray, r: float, n_steps: int, x: FArray, eps: FArray, bx: int,
                     bv: int, il: int, iva: int, ivb: int, vrow: FArray, has_vr: bool, rx: FArray,
                     ra: FArray, rv: FArray, jac: FArray) -> None:  # pragma: no cover - compiled
    """One period of every column (recorded) and the Jacobian of its period map: the product
    of the steps' Jacobians -- over a run of uncut steps in one contact mode the power of its
    RK4 step matrix (:func:`~.contact_steps._run_jacobian`), :func:`_cut_jacobian` for a step
    cut once, central differences of the step (steps ``eps``) where it is cut more than once."""
    b, n = x.shape
    xn, xm, xs, junk, w = _scratch(n)
    xp = np.empty(n)
    xq = np.empty(n)
    js = np.empty((n, n))
    tmp = np.empty((n, n))
    xf = np.empty(n)
    wk = np.empty((4, n, n))
    w8 = np.empty((9, n))
    n_pow = 1
    while (1 << n_pow) <= n_steps:
        n_pow += 1
    pw = np.empty((3, n_pow, n, n))
    pw_have = np.zeros(3, np.int64)
    dphi = 2.0 * math.pi / n_steps
    sn, cs = _phase_tables(n_steps)
    for c in range(b):
        ac, gc, pc, fc = a[c], g[c], p[c], f[c]
        pw_have[:] = 0
        jm = np.eye(n)  # the Jacobian of the steps so far
        run_m, run_k = 0, 0  # the uncut steps not yet in jm: mode index, count
        om = omega[c]
        h = dphi / om
        half = half_gap[c]
        xc = x[c].copy()
        for i in range(n_steps):
            m0 = _mode(xc[il] - r * sn[i, 0], half)
            mi = m0 + 1
            _affine_step(pc, fc, mi, i, sn, cs, xc, xn)
            _record(c, i, xc, _deriv_row(ac[mi], gc[mi], xc, r * sn[i, 0],
                                         r * cs[i, 0], -r * sn[i, 0], bv),
                    bx, vrow, has_vr, rx, ra, rv)
            m1 = _mode(xn[il] - r * sn[i, 2], half)
            if m1 == m0:
                if run_k > 0 and run_m != mi:
                    _run_jacobian(pc, run_m, run_k, pw, pw_have, jm, tmp)
                    run_k = 0
                run_m = mi
                run_k += 1
                xc[:] = xn
                continue
            if run_k > 0:
                _run_jacobian(pc, run_m, run_k, pw, pw_have, jm, tmp)
                run_k = 0
            xf[:] = xn
            tau = _cut(ac, gc, half, om, h, r, i, dphi, sn, cs, il, iva, ivb, m0, m1, xc,
                       xn, xm, xs, junk, w)
            if tau >= 0.0:
                _cut_jacobian(ac, pc[mi], half, om, h, r, i, dphi, sn, cs, il, iva,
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
            _matmul_into(js, jm, tmp)
            jm[:, :] = tmp
            xc[:] = xn
        if run_k > 0:
            _run_jacobian(pc, run_m, run_k, pw, pw_have, jm, tmp)
        x[c] = xc
        jac[c] = jm
