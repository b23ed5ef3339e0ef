"""The fit's surrogate (:mod:`shakerctl.analyses.diagnose.surrogate`) is the tensor-product
not-a-knot cubic interpolant of the table, per configuration."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline, make_interp_spline

from shakerctl.analyses.diagnose.surrogate import TensorSpline, _basis

SHAPES = [(True, (18,)), (True, (9, 5, 4)), (False, (5, 4)), (False, (8,)),
          (False, (5, 4, 6)), (True, (9, 5, 4, 6))]


def _table(rng: np.random.Generator, has_local: bool, dims: tuple[int, ...], n_cfg: int = 7
           ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    axes = [np.linspace(-1.0, 5.0, n) if (q == 0 and has_local)
            else np.sort(rng.uniform(0.0, 1.0, n)) for q, n in enumerate(dims)]
    return axes, rng.normal(size=(n_cfg, *dims)), rng.normal(size=(n_cfg, *dims))


@pytest.mark.parametrize(("has_local", "dims"), SHAPES)
def test_surrogate_is_the_sequential_1d_interpolation(has_local: bool,
                                                      dims: tuple[int, ...]) -> None:
    """At random points: equal (to rounding) to interpolating axis by axis with scipy's 1-D
    not-a-knot spline, last axis first, through the point's configuration's data."""
    rng = np.random.default_rng(len(dims) + 10 * has_local)
    axes, s, lna = _table(rng, has_local, dims)
    spline = TensorSpline.interpolate(axes, s, lna, has_local)
    m, n_groups = 25, 4
    cfg = rng.integers(0, s.shape[0], m)
    group = rng.integers(0, n_groups, m)
    lnl = rng.uniform(axes[0][0], axes[0][-1], n_groups) if has_local else None
    phi = np.array([rng.uniform(ax[0], ax[-1]) for ax in axes[int(has_local):]])
    got_s, got_a = spline(cfg, group, lnl, phi)
    for j in range(m):
        x = ([lnl[group[j]]] if lnl is not None else []) + list(phi)
        for got, tab in ((got_s[j], s), (got_a[j], lna)):
            v = tab[cfg[j]]
            for q in range(len(dims) - 1, -1, -1):
                v = make_interp_spline(axes[q], v, k=3, axis=q)(x[q])
            assert got == pytest.approx(float(v), abs=1e-11)


def test_surrogate_reproduces_the_table_at_its_nodes() -> None:
    rng = np.random.default_rng(3)
    axes, s, lna = _table(rng, True, (9, 5, 4))
    spline = TensorSpline.interpolate(axes, s, lna, True)
    n_loc = len(axes[0])
    for j in range(s.shape[0]):
        for b in range(5):
            for c in range(4):
                got_s, got_a = spline(np.full(n_loc, j), np.arange(n_loc), axes[0],
                                      np.array([axes[1][b], axes[2][c]]))
                np.testing.assert_allclose(got_s, s[j, :, b, c], atol=1e-12)
                np.testing.assert_allclose(got_a, lna[j, :, b, c], atol=1e-12)


def test_basis_is_scipys_and_a_partition_of_unity() -> None:
    """The four non-zero B-splines and their derivatives equal scipy's (``BSpline``)."""
    knots = make_interp_spline(np.linspace(0.0, 1.0, 6), np.zeros(6), k=3).t
    n_coef = len(knots) - 4
    x = np.concatenate([np.linspace(0.0, 1.0, 41), [0.2, 0.6]])  # ends and interior nodes
    for xm in x:
        i, b, db = _basis(knots, float(xm))
        assert b.sum() == pytest.approx(1.0, abs=1e-14)
        assert np.all(b >= -1e-15)
        for r in range(4):
            unit = np.zeros(n_coef)
            unit[i - 3 + r] = 1.0
            spl = BSpline(knots, unit, 3)
            assert b[r] == pytest.approx(float(spl(xm)), abs=1e-13)
            assert db[r] == pytest.approx(float(spl.derivative()(xm)), abs=1e-11)


@pytest.mark.parametrize(("has_local", "dims"), SHAPES)
def test_surrogate_jacobian_is_the_derivative(has_local: bool, dims: tuple[int, ...]) -> None:
    """The analytic derivatives (what the fit's least squares uses) against central
    differences of the surrogate itself."""
    rng = np.random.default_rng(7 + len(dims))
    axes, s, lna = _table(rng, has_local, dims)
    spline = TensorSpline.interpolate(axes, s, lna, has_local)
    m, n_groups, h = 20, 3, 1e-6
    cfg = rng.integers(0, s.shape[0], m)
    group = rng.integers(0, n_groups, m)
    lnl = rng.uniform(axes[0][1], axes[0][-2], n_groups) if has_local else None
    phi = np.array([rng.uniform(ax[1], ax[-2]) for ax in axes[int(has_local):]])
    ds, da, ds_l, da_l = spline.jacobian(cfg, group, lnl, phi)
    for q in range(len(phi)):
        up, dn = phi.copy(), phi.copy()
        up[q] += h
        dn[q] -= h
        (s1, a1), (s0, a0) = spline(cfg, group, lnl, up), spline(cfg, group, lnl, dn)
        np.testing.assert_allclose(ds[:, q], (s1 - s0) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(da[:, q], (a1 - a0) / (2 * h), atol=1e-7)
    if lnl is None:
        assert not ds_l.any() and not da_l.any()
        return
    (s1, a1), (s0, a0) = spline(cfg, group, lnl + h, phi), spline(cfg, group, lnl - h, phi)
    np.testing.assert_allclose(ds_l, (s1 - s0) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(da_l, (a1 - a0) / (2 * h), atol=1e-7)


def test_fit_jacobian_columns_are_the_present_angles() -> None:
    """The fit's residual Jacobian (:func:`shakerctl.analyses.diagnose.fit.
    _residual_jacobian`): the global columns, then one column per angle present in the
    parameters; a reading of an angle not among them has no local column (built here from
    the spline's derivatives and one-hot columns of the present angles)."""
    from types import SimpleNamespace

    from shakerctl.analyses.diagnose import fit

    rng = np.random.default_rng(11)
    axes, s, lna = _table(rng, True, (9, 5), n_cfg=6)
    spline = TensorSpline.interpolate(axes, s, lna, True)
    tab = fit.Table(SimpleNamespace(n_global=1, local=object()), tuple(axes), s, lna,
                    spline)  # type: ignore[arg-type]
    n = 20
    has_a = np.r_[np.ones(n - 3, bool), np.zeros(3, bool)]
    prob = SimpleNamespace(has_s=np.ones(n, bool), has_a=has_a, sig_a=np.full(n, 0.07),
                           sig_s=0.02, stroke=rng.normal(size=n),
                           accel=np.exp(rng.normal(size=n)), group=rng.integers(0, 3, n),
                           cfg=rng.integers(0, 6, n), n_groups=3, n=n)
    present, lnl, phi = np.array([True, False, True]), np.array([1.0, 2.0, 3.0]), np.array([0.4])
    got = fit._residual_jacobian(tab, prob, np.arange(n), phi, lnl, present)  # type: ignore[arg-type]
    ds, da, ds_l, da_l = spline.jacobian(prob.cfg, prob.group, lnl, phi)
    onehot = (prob.group[:, None] == np.flatnonzero(present)[None, :]).astype(float)
    want = np.vstack([-np.hstack([ds, onehot * ds_l[:, None]]) / prob.sig_s,
                      -np.hstack([da, onehot * da_l[:, None]])[has_a] / 0.07])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
