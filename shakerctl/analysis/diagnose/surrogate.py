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

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import make_interp_spline

Arr = NDArray[np.float64]
DEGREE = 3


def bspline_basis(knots: Arr, x: Arr) -> tuple[NDArray[np.int64], Arr]:
    """The ``DEGREE + 1`` non-zero cubic B-splines at ``x`` (Cox-de Boor recursion).

    Returns the knot interval ``i`` of every ``x`` (``knots[i] <= x < knots[i + 1]``, the last
    interval closed) and ``B[m, r] = B_{i - 3 + r}(x_m)``; ``x`` outside the knots is
    extrapolated from the end polynomial pieces (the callers clip first).
    """
    k = DEGREE
    xs = np.atleast_1d(np.asarray(x, dtype=float))
    n_coef = len(knots) - k - 1
    i = np.clip(np.searchsorted(knots, xs, side="right") - 1, k, n_coef - 1)
    basis = np.zeros((len(xs), k + 1))
    basis[:, 0] = 1.0
    left = np.zeros((len(xs), k + 1))
    right = np.zeros((len(xs), k + 1))
    for j in range(1, k + 1):
        left[:, j] = xs - knots[i + 1 - j]
        right[:, j] = knots[i + j] - xs
        saved = np.zeros(len(xs))
        for r in range(j):
            temp = basis[:, r] / (right[:, r + 1] + left[:, j - r])
            basis[:, r] = saved + right[:, r + 1] * temp
            saved = left[:, j - r] * temp
        basis[:, j] = saved
    return i.astype(np.int64), basis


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
        k = DEGREE
        red = self.coef
        if self.knots:
            # the global axes' bases (one point each), contracted in one product
            window = []
            weight = np.ones(())
            for q, t in enumerate(self.knots):
                i, b = _scalar_basis(t, float(phi[q]))
                window.append(slice(i - k, i + 1))
                weight = np.multiply.outer(weight, b)
            letters = "abcdefgh"[:len(self.knots)]
            rest = "xyz"[:red.ndim - len(self.knots)]
            red = np.einsum(f"{letters}{rest},{letters}->{rest}", red[tuple(window)], weight)
        if self.local_knots is None:
            out = red[:, cfg]
            return out[0], out[1]
        assert lnlocal is not None
        ln_g = np.where(np.isfinite(lnlocal), lnlocal, self.local_knots[0])
        iv, bv = bspline_basis(self.local_knots, ln_g)  # per group
        cols = ((iv - k)[:, None] + np.arange(k + 1))[group]  # (m, 4)
        vals = red[:, cfg[:, None], cols]  # (2, m, 4)
        out = (vals * bv[group]).sum(axis=2)
        return out[0], out[1]


def _scalar_basis(knots: Arr, x: float) -> tuple[int, Arr]:
    """:func:`bspline_basis` at one point, in plain floats (the fit calls it very often)."""
    k = DEGREE
    n_coef = len(knots) - k - 1
    t = knots.tolist()
    i = min(max(int(np.searchsorted(knots, x, side="right")) - 1, k), n_coef - 1)
    basis = [1.0] + [0.0] * k
    left = [0.0] * (k + 1)
    right = [0.0] * (k + 1)
    for j in range(1, k + 1):
        left[j] = x - t[i + 1 - j]
        right[j] = t[i + j] - x
        saved = 0.0
        for r in range(j):
            temp = basis[r] / (right[r + 1] + left[j - r])
            basis[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        basis[j] = saved
    return i, np.array(basis)
