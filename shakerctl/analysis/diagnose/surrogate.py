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


    def jacobian(self, cfg: NDArray[np.int64], group: NDArray[np.int64], lnlocal: Arr | None,
                 phi: Arr) -> tuple[Arr, Arr, Arr, Arr]:
        """Derivatives at the points of :meth:`__call__`: stroke and ln(acceleration) with
        respect to every global coordinate, ``(m, n_global)`` each, and to the point's own
        ``ln local``, ``(m,)`` each (zeros without that axis)."""
        k = DEGREE
        red = self.coef
        m = len(cfg)
        n_glob = len(self.knots)
        if n_glob:
            window = []
            bases = []
            for q, t in enumerate(self.knots):
                i, b, db = _scalar_basis_d(t, float(phi[q]))
                window.append(slice(i - k, i + 1))
                bases.append((b, db))
            # one weight tensor per derivative: the derivative basis on axis q, values elsewhere
            weights = []
            for q in range(n_glob):
                w = np.ones(())
                for r, (b, db) in enumerate(bases):
                    w = np.multiply.outer(w, db if r == q else b)
                weights.append(w)
            letters = "abcdefgh"[:n_glob]
            rest = "xyz"[:red.ndim - n_glob]
            red_d = np.einsum(f"{letters}{rest},n{letters}->n{rest}", red[tuple(window)],
                              np.stack(weights))  # (n_glob, 2, cfg, local?)
            w0 = np.ones(())
            for b, _ in bases:
                w0 = np.multiply.outer(w0, b)
            red = np.einsum(f"{letters}{rest},{letters}->{rest}", red[tuple(window)], w0)
        else:
            red_d = np.zeros((0, *red.shape))
        if self.local_knots is None:
            d = red_d[:, :, cfg]  # (n_glob, 2, m)
            return d[:, 0].T, d[:, 1].T, np.zeros(m), np.zeros(m)
        assert lnlocal is not None
        ln_g = np.where(np.isfinite(lnlocal), lnlocal, self.local_knots[0])
        per = [_scalar_basis_d(self.local_knots, float(x)) for x in ln_g]
        iv = np.array([p[0] for p in per])
        bv = np.array([p[1] for p in per])
        dbv = np.array([p[2] for p in per])
        cols = ((iv - k)[:, None] + np.arange(k + 1))[group]  # (m, 4)
        vals = red[:, cfg[:, None], cols]  # (2, m, 4)
        dl = (vals * dbv[group]).sum(axis=2)
        dg = (red_d[:, :, cfg[:, None], cols] * bv[group]).sum(axis=3)  # (n_glob, 2, m)
        return dg[:, 0].T, dg[:, 1].T, dl[0], dl[1]


def _scalar_basis_d(knots: Arr, x: float) -> tuple[int, Arr, Arr]:
    """:func:`_scalar_basis` and the derivatives of the same four cubic B-splines,
    ``B'_{j,3} = 3 (B_{j,2} / (t_{j+3} - t_j) - B_{j+1,2} / (t_{j+4} - t_{j+1}))`` (de Boor
    (1978), ch. X), from the quadratic stage of the recursion."""
    k = DEGREE
    n_coef = len(knots) - k - 1
    t = knots.tolist()
    i = min(max(int(np.searchsorted(knots, x, side="right")) - 1, k), n_coef - 1)
    basis = [1.0] + [0.0] * k
    left = [0.0] * (k + 1)
    right = [0.0] * (k + 1)
    quad = [0.0] * k
    for j in range(1, k + 1):
        if j == k:
            quad = basis[:k]  # B_{i-2..i, 2}
        left[j] = x - t[i + 1 - j]
        right[j] = t[i + j] - x
        saved = 0.0
        for r in range(j):
            temp = basis[r] / (right[r + 1] + left[j - r])
            basis[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        basis[j] = saved
    deriv = []
    for r in range(k + 1):
        j = i - k + r  # cubic B_{j,3}; quadratic B_{j,2} is quad[j - (i - 2)]
        lo = quad[j - i + 2] if 0 <= j - i + 2 < k else 0.0
        hi = quad[j - i + 3] if 0 <= j - i + 3 < k else 0.0
        d_lo = t[j + k] - t[j]
        d_hi = t[j + k + 1] - t[j + 1]
        deriv.append(k * ((lo / d_lo if d_lo > 0 else 0.0) - (hi / d_hi if d_hi > 0 else 0.0)))
    return i, np.array(basis), np.array(deriv)


def _scalar_basis(knots: Arr, x: float) -> tuple[int, Arr]:
    """:func:`bspline_basis` at one point, in plain floats (the fit calls it very often)."""
    i, basis, _ = _scalar_basis_d(knots, x)
    return i, basis
