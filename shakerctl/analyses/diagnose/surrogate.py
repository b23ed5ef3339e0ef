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
        red = self._contract_globals(phi, derivatives=False)[0]
        if self.local_knots is None:
            out = red[:, cfg]
            return out[0], out[1]
        cols, b, _ = self._local_bases(group, lnlocal)
        out = (red[:, cfg[:, None], cols] * b).sum(axis=2)
        return out[0], out[1]

    def jacobian(self, cfg: NDArray[np.int64], group: NDArray[np.int64], lnlocal: Arr | None,
                 phi: Arr) -> tuple[Arr, Arr, Arr, Arr]:
        """Derivatives at the points of :meth:`__call__`: stroke and ln(acceleration) with
        respect to every global coordinate, ``(m, n_global)`` each, and to the point's own
        ``ln local``, ``(m,)`` each (zeros without that axis)."""
        red_all = self._contract_globals(phi, derivatives=True)
        red, red_d = red_all[0], red_all[1:]  # values; (n_global, 2, cfg, local?)
        if self.local_knots is None:
            d = red_d[:, :, cfg]  # (n_global, 2, m)
            return d[:, 0].T, d[:, 1].T, np.zeros(len(cfg)), np.zeros(len(cfg))
        cols, b, db = self._local_bases(group, lnlocal)
        dl = (red[:, cfg[:, None], cols] * db).sum(axis=2)
        dg = (red_d[:, :, cfg[:, None], cols] * b).sum(axis=3)  # (n_global, 2, m)
        return dg[:, 0].T, dg[:, 1].T, dl[0], dl[1]

    def _contract_globals(self, phi: Arr, derivatives: bool) -> Arr:
        """The coefficients with the global axes evaluated at ``phi``: ``(1, 2, cfg,
        local?)``, or with ``derivatives`` also the derivative along each global axis
        (``(1 + n_global, ...)``), in one contraction of the window of the four non-zero
        B-splines per axis."""
        if not self.knots:
            return self.coef[None]
        k = DEGREE
        window = []
        bases = []
        for q, t in enumerate(self.knots):
            i, b, db = _basis(t, float(phi[q]))
            window.append(slice(i - k, i + 1))
            bases.append((b, db))
        # one weight tensor per output: values on every axis, or the derivative on axis q
        which: list[int | None] = [None, *(range(len(bases)) if derivatives else ())]
        weights = []
        for axis in which:
            w = np.ones(())
            for r, (b, db) in enumerate(bases):
                w = np.multiply.outer(w, db if r == axis else b)
            weights.append(w)
        letters = "abcdefgh"[:len(self.knots)]
        rest = "xyz"[:self.coef.ndim - len(self.knots)]
        return np.asarray(np.einsum(f"{letters}{rest},n{letters}->n{rest}",
                                    self.coef[tuple(window)], np.stack(weights)))

    def _local_bases(self, group: NDArray[np.int64], lnlocal: Arr | None
                     ) -> tuple[NDArray[np.int64], Arr, Arr]:
        """Per point: the coefficient columns of its group's ``ln local`` and the values and
        derivatives of the four B-splines there (computed once per group)."""
        assert self.local_knots is not None and lnlocal is not None
        ln_g = np.where(np.isfinite(lnlocal), lnlocal, self.local_knots[0])
        first, b, db = _bases(self.local_knots, ln_g)
        cols = (first[:, None] - DEGREE + np.arange(DEGREE + 1))[group]  # (m, 4)
        return cols, b[group], db[group]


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
    """Compile (or load from numba's cache) the basis in this process."""
    _bases(np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]), np.array([0.5]))


def _bases(knots: Arr, xs: Arr) -> tuple[NDArray[np.int64], Arr, Arr]:
    """:func:`_basis` at every ``xs``: intervals ``(m,)``, values and derivatives ``(m, 4)``."""
    xs = np.ascontiguousarray(xs, dtype=float)
    b = np.empty((xs.size, DEGREE + 1))
    db = np.empty((xs.size, DEGREE + 1))
    i = np.empty(xs.size, dtype=np.int64)
    _bases_into(np.asarray(knots, dtype=float), xs, i, b, db)
    return i, b, db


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
def _bases_into(t: Arr, xs: Arr, i: NDArray[np.int64], basis: Arr, deriv: Arr) -> None:
    for q in range(xs.size):
        i[q] = _basis_into(t, xs[q], basis[q], deriv[q])
