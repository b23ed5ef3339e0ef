"""Small bounded least squares: a projected Levenberg-Marquardt method for the surrogate fits.

The diagnosis fits every candidate thousands of times on its table's surrogate (a handful of
parameters, tens of residuals, an analytic Jacobian): at that size the cost of
``scipy.optimize.least_squares`` is its own bookkeeping per iteration (a singular value
decomposition, the reflective step's scaling, feasibility checks), several times that of
the surrogate.  This solver takes the same steps in a few small dense solves:

* the Levenberg-Marquardt step ``(J_F' J_F + mu I) d = -J_F' r`` on the free set ``F``
  (a parameter at a bound whose gradient points out of the box is held there), projected
  onto the box ``[lo, hi]``;
* the damping updated from the ratio of actual to predicted reduction (Nielsen (1999));
* stopped, as ``least_squares`` is, when an accepted step lowers the cost by less than
  ``ftol`` of it, moves ``x`` by less than ``xtol (xtol + |x|)``, or the projected gradient
  is below ``gtol``; or after ``max_nfev`` evaluations of the residuals.

References
----------
Marquardt, D. W. (1963), An algorithm for least-squares estimation of nonlinear parameters,
*J. SIAM* 11(2), 431-441.
Nielsen, H. B. (1999), Damping parameter in Marquardt's method, IMM-REP-1999-05, Technical
University of Denmark.
Kanzow, C., Yamashita, N., Fukushima, M. (2004), Levenberg-Marquardt methods with strong
local convergence properties for solving nonlinear equations with convex constraints,
*J. Comput. Appl. Math.* 172, 375-397 (the projected step).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Arr = NDArray[np.float64]


@dataclass(frozen=True)
class BoxFit:
    """The minimiser of ``||r(x)||^2`` on the box: ``x``, the residuals and Jacobian there,
    the number of residual evaluations and the reason it stopped."""

    x: Arr
    fun: Arr
    jac: Arr
    nfev: int
    status: str  # "ftol", "xtol", "gtol" or "max_nfev"

    @property
    def cost(self) -> float:
        """``||r(x)||^2``."""
        return float(self.fun @ self.fun)


def _free(x: Arr, g: Arr, lo: Arr, hi: Arr) -> NDArray[np.bool_]:
    """Parameters not held at a bound: at ``lo`` with ``g > 0`` or at ``hi`` with ``g < 0``
    the descent direction leaves the box."""
    return ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))


def _projected_gradient(x: Arr, g: Arr, lo: Arr, hi: Arr) -> float:
    """``max |P(x - g) - x|``: zero exactly at a stationary point of the box problem."""
    return float(np.max(np.abs(np.clip(x - g, lo, hi) - x))) if x.size else 0.0


def box_least_squares(fun_jac: Callable[[Arr], tuple[Arr, Arr]], x0: Arr,
                      lo: Arr, hi: Arr, *, ftol: float = 1e-8, xtol: float = 1e-8,
                      gtol: float = 1e-8, max_nfev: int = 200) -> BoxFit:
    """Minimise ``||r(x)||^2`` for ``lo <= x <= hi`` from ``x0`` (clipped into the box).

    Parameters
    ----------
    fun_jac
        residuals ``(m,)`` and their Jacobian ``(m, n)`` at ``x`` (one call for both: the
        Jacobian of a rejected step is not used).
    x0, lo, hi
        start and bounds, ``(n,)``.
    ftol, xtol, gtol
        stopping tolerances, as ``scipy.optimize.least_squares`` reads them.
    max_nfev
        most evaluations of ``fun_jac``.

    Returns
    -------
    BoxFit
        ``x``, the residuals and Jacobian there, evaluations, stopping reason.
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    r, jm = fun_jac(x)
    nfev = 1
    cost = float(r @ r)
    n = x.size
    g = jm.T @ r
    jtj = jm.T @ jm
    mu = max(1e-3 * float(np.max(np.diag(jtj))), 1e-12) if n else 1e-12
    nu = 2.0
    status = "max_nfev"
    while True:
        if _projected_gradient(x, g, lo, hi) <= gtol:
            status = "gtol"
            break
        if nfev >= max_nfev:
            break
        free = _free(x, g, lo, hi)
        step = np.zeros(n)
        a = jtj[np.ix_(free, free)] + mu * np.eye(int(free.sum()))
        step[free] = np.linalg.solve(a, -g[free])
        x_new = np.clip(x + step, lo, hi)
        dx = x_new - x
        # the reduction the linear model predicts for the step actually taken (projected)
        predicted = -(2.0 * float(g @ dx) + float(dx @ jtj @ dx))
        r_new, j_new = fun_jac(x_new)
        nfev += 1
        cost_new = float(r_new @ r_new)
        actual = cost - cost_new
        if predicted > 0 and actual > 0:
            rho = actual / predicted
            small_x = float(np.linalg.norm(dx)) <= xtol * (xtol + float(np.linalg.norm(x)))
            x, r, cost, jm = x_new, r_new, cost_new, j_new
            g = jm.T @ r
            jtj = jm.T @ jm
            mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            if actual < ftol * (cost + actual):
                status = "ftol"
                break
            if small_x:
                status = "xtol"
                break
        else:
            if float(np.linalg.norm(dx)) <= xtol * (xtol + float(np.linalg.norm(x))):
                status = "xtol"
                break
            mu *= nu
            nu *= 2.0
    return BoxFit(x, r, jm, nfev, status)
