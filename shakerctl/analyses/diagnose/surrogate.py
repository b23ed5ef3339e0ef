"""The fit's surrogate: a not-a-knot cubic tensor-product spline per test configuration.

A table holds the candidate's stroke and ln(acceleration) on ``configurations x (ln local) x
phi_1 x ...``.  Every reading sits exactly on a configuration node, so only the parameter axes
are interpolated: per configuration, the interpolating cubic spline with not-a-knot end
conditions on every parameter axis (de Boor (1978), *A Practical Guide to Splines*, ch. XVII,
tensor-product interpolation: solve the 1-D interpolation along each axis in turn).  This is
the interpolant of ``scipy.interpolate.RegularGridInterpolator(method="cubic")`` on the same
nodes (the configuration axis, interpolated there too, reproduces its nodes), evaluated
without its per-call validation and with the basis of the global parameters, the same for
every point of a call, computed once.  The fit evaluates it tens of thousands of times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import make_interp_spline

Arr = NDArray[np.float64]
DEGREE = 3


@dataclass(frozen=True)
class TensorSpline:
    """Stroke and ln(acceleration) of every configuration as splines of the table axes.

    ``coef[c_1, ..., c_g, v, cfg(, c_local)]``: B-spline coefficients on the knots
    ``knots[q]`` of the global axes (first, so that a call's window of them is a few
    contiguous blocks), of value ``v`` (0 stroke, 1 ln a), per configuration, and on the knots
    ``local_knots`` of ``ln local`` (the variable machine's per-angle parameter), which varies
    from valve angle to valve angle; the global axes are shared by the points of one call.
    """

    knots: tuple[Arr, ...]
    local_knots: Arr | None
    coef: Arr

    @classmethod
    def interpolate(cls, axes: tuple[Arr, ...] | list[Arr], s: Arr, lna: Arr,
                    has_local: bool) -> TensorSpline:
        """The interpolating spline of the table ``s[cfg, (local,) global...]``, ``lna``
        likewise."""
        c = np.stack([np.asarray(s, dtype=float), np.asarray(lna, dtype=float)])
        knots = []
        for q, ax in enumerate(axes):
            spl = make_interp_spline(np.asarray(ax, dtype=float), c, k=DEGREE, axis=q + 2)
            knots.append(np.asarray(spl.t))
            c = np.moveaxis(np.asarray(spl.c), 0, q + 2)  # BSpline puts its axis first
        off = int(has_local)
        n_glob = len(axes) - off
        # (v, cfg, local?, g...) -> (g..., v, cfg, local?)
        c = np.moveaxis(c, list(range(2 + off, 2 + off + n_glob)), list(range(n_glob)))
        return cls(tuple(knots[off:]), knots[0] if has_local else None,
                   np.ascontiguousarray(c))

    def __call__(self, cfg: NDArray[np.int64], group: NDArray[np.int64],
                 lnlocal: Arr | None, phi: Arr) -> tuple[Arr, Arr]:
        """Stroke and ln(acceleration) at points of configurations ``cfg`` and valve-angle
        groups ``group`` (per point), with ``lnlocal`` per group (if the table has that axis;
        finite for every group of the points) and the global coordinates ``phi``."""
        val, _, _ = self._evaluate(cfg, group, lnlocal, phi, derivatives=False)
        return val[0], val[1]

    def jacobian(self, cfg: NDArray[np.int64], group: NDArray[np.int64], lnlocal: Arr | None,
                 phi: Arr) -> tuple[Arr, Arr, Arr, Arr]:
        """Derivatives at the points of :meth:`__call__`: stroke and ln(acceleration) with
        respect to every global coordinate, ``(m, n_global)`` each, and to the point's own
        ``ln local``, ``(m,)`` each (zeros without that axis)."""
        _, dg, dl = self._evaluate(cfg, group, lnlocal, phi, derivatives=True)
        return dg[:, 0].T, dg[:, 1].T, dl[0], dl[1]

    def values_and_jacobian(self, cfg: NDArray[np.int64], group: NDArray[np.int64],
                            lnlocal: Arr | None, phi: Arr
                            ) -> tuple[Arr, Arr, Arr]:
        """:meth:`__call__` and :meth:`jacobian` in one pass: values ``(2, m)`` (stroke, ln a),
        global derivatives ``(n_global, 2, m)``, ``ln local`` derivatives ``(2, m)``."""
        return self._evaluate(cfg, group, lnlocal, phi, derivatives=True)

    def _evaluate(self, cfg: NDArray[np.int64], group: NDArray[np.int64],
                  lnlocal: Arr | None, phi: Arr, derivatives: bool) -> tuple[Arr, Arr, Arr]:
        """The spline at the points, summed over the ``4^n_global`` non-zero tensor B-splines
        of the global coordinates and the four of each point's ``ln local`` (compiled)."""
        n_glob = len(self.knots)
        gshape = np.array(self.coef.shape[:n_glob], dtype=np.int64)
        rest = self.coef.shape[n_glob:]
        n_loc = rest[2] if self.local_knots is not None else 1
        coef = self.coef.reshape(-1, 2, rest[1], n_loc)
        kflat = (np.concatenate(self.knots) if self.knots else np.zeros(0))
        koff = np.concatenate([[0], np.cumsum([len(t) for t in self.knots])]).astype(np.int64)
        if self.local_knots is not None:
            assert lnlocal is not None
            ln_g = np.where(np.isfinite(lnlocal), lnlocal, self.local_knots[0])
            lknots = np.asarray(self.local_knots, dtype=float)
        else:
            ln_g, lknots = np.zeros(0), np.zeros(0)
        m = len(cfg)
        val = np.zeros((2, m))
        dg = np.zeros((n_glob, 2, m))
        dl = np.zeros((2, m))
        _evaluate_into(coef, gshape, kflat, koff, np.asarray(phi, dtype=float),
                       lknots, np.ascontiguousarray(ln_g, dtype=float),
                       np.asarray(cfg, dtype=np.int64), np.asarray(group, dtype=np.int64),
                       derivatives, val, dg, dl)
        return val, dg, dl


def _basis(knots: Arr, x: float) -> tuple[int, Arr, Arr]:
    """The ``DEGREE + 1`` non-zero cubic B-splines at ``x`` and their derivatives.

    Returns the knot interval ``i`` (``knots[i] <= x < knots[i + 1]``, the last interval
    closed), ``B[r] = B_{i - 3 + r, 3}(x)`` by the Cox-de Boor recursion, and
    ``B'_{j,3} = 3 (B_{j,2} / (t_{j+3} - t_j) - B_{j+1,2} / (t_{j+4} - t_{j+1}))`` (de Boor
    (1978), ch. X) from its quadratic stage (compiled: the fit calls it very often).
    """
    b = np.empty(DEGREE + 1)
    db = np.empty(DEGREE + 1)
    i = _basis_into(np.asarray(knots, dtype=float), float(x), b, db)
    return int(i), b, db


def warm() -> None:
    """Compile (or load from numba's cache) the spline's kernels in this process."""
    knots = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])
    spline = TensorSpline((knots,), knots, np.zeros((4, 2, 1, 4)))
    spline.values_and_jacobian(np.zeros(1, np.int64), np.zeros(1, np.int64), np.array([0.5]),
                               np.array([0.5]))


@numba.njit(cache=True, error_model="numpy")
def _basis_into(t: Arr, x: float, basis: Arr, deriv: Arr) -> int:
    """:func:`_basis` into ``basis`` and ``deriv`` (length 4); returns the interval."""
    k = DEGREE
    n_coef = len(t) - k - 1
    i = min(max(int(np.searchsorted(t, x, side="right")) - 1, k), n_coef - 1)
    left = np.zeros(k + 1)
    right = np.zeros(k + 1)
    quad = np.zeros(k)
    basis[:] = 0.0
    basis[0] = 1.0
    for j in range(1, k + 1):
        if j == k:
            quad[:] = basis[:k]  # B_{i-2..i, 2}
        left[j] = x - t[i + 1 - j]
        right[j] = t[i + j] - x
        saved = 0.0
        for r in range(j):
            temp = basis[r] / (right[r + 1] + left[j - r])
            basis[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        basis[j] = saved
    for r in range(k + 1):
        j = i - k + r  # cubic B_{j,3}; quadratic B_{j,2} is quad[j - (i - 2)]
        lo = quad[r - 1] if 0 <= r - 1 < k else 0.0
        hi = quad[r] if r < k else 0.0
        d_lo = t[j + k] - t[j]
        d_hi = t[j + k + 1] - t[j + 1]
        deriv[r] = k * ((lo / d_lo if d_lo > 0 else 0.0) - (hi / d_hi if d_hi > 0 else 0.0))
    return i


@numba.njit(cache=True, error_model="numpy")
def _evaluate_into(coef: Arr, gshape: NDArray[np.int64], kflat: Arr,
                   koff: NDArray[np.int64], phi: Arr, lknots: Arr, ln_g: Arr,
                   cfg: NDArray[np.int64], group: NDArray[np.int64], derivatives: bool,
                   val: Arr, dg: Arr, dl: Arr) -> None:
    """``coef[(g...), v, cfg, local]`` (the global axes flattened) at the points into ``val``
    ``(2, m)``, ``dg`` ``(n_global, 2, m)`` and ``dl`` ``(2, m)``."""
    k = DEGREE
    n_glob = gshape.size
    first = np.empty(n_glob, dtype=np.int64)
    b = np.empty((n_glob, k + 1))
    db = np.empty((n_glob, k + 1))
    for q in range(n_glob):
        first[q] = _basis_into(kflat[koff[q]:koff[q + 1]], phi[q], b[q], db[q]) - k
    stride = np.ones(n_glob, dtype=np.int64)
    for q in range(n_glob - 2, -1, -1):
        stride[q] = stride[q + 1] * gshape[q + 1]
    n_combo = (k + 1) ** n_glob
    offs = np.empty(n_combo, dtype=np.int64)
    w = np.empty(n_combo)
    wd = np.zeros((n_glob, n_combo))
    for c in range(n_combo):
        rem = c
        off = 0
        wc = 1.0
        for q in range(n_glob - 1, -1, -1):
            d = rem % (k + 1)
            rem //= k + 1
            off += (first[q] + d) * stride[q]
            wc *= b[q, d]
        offs[c] = off
        w[c] = wc
        if derivatives:
            for q in range(n_glob):
                rem = c
                wq = 1.0
                for r in range(n_glob - 1, -1, -1):
                    d = rem % (k + 1)
                    rem //= k + 1
                    wq *= db[r, d] if r == q else b[r, d]
                wd[q, c] = wq
    has_local = lknots.size > 0
    n_groups = ln_g.size
    lfirst = np.zeros(max(n_groups, 1), dtype=np.int64)
    lb = np.zeros((max(n_groups, 1), k + 1))
    ldb = np.zeros((max(n_groups, 1), k + 1))
    if has_local:
        for gi in range(n_groups):
            lfirst[gi] = _basis_into(lknots, ln_g[gi], lb[gi], ldb[gi]) - k
    for i in range(cfg.size):
        ci = cfg[i]
        for v in range(2):
            s_val = 0.0
            s_loc = 0.0
            for c in range(n_combo):
                if has_local:
                    gi = group[i]
                    x = 0.0
                    xd = 0.0
                    for r in range(k + 1):
                        cr = coef[offs[c], v, ci, lfirst[gi] + r]
                        x += lb[gi, r] * cr
                        xd += ldb[gi, r] * cr
                else:
                    x = coef[offs[c], v, ci, 0]
                    xd = 0.0
                s_val += w[c] * x
                if derivatives:
                    s_loc += w[c] * xd
                    for q in range(n_glob):
                        dg[q, v, i] += wd[q, c] * x
            val[v, i] = s_val
            dl[v, i] = s_loc

