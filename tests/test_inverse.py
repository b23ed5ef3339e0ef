"""The inverse: damping coefficient from a measured stroke, the bound, and no silent clipping."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shakerctl.analyses.inverse import (
    STATUS_ABOVE,
    STATUS_FLAT,
    STATUS_OK,
    STATUS_TWO,
    STATUS_ZERO,
    damping_band,
    solve_damping,
    stroke_vs_damping,
)
from shakerctl.errors import InputError
from shakerctl.io import dumps
from shakerctl.model.network import Dashpot, StructuralDamping
from shakerctl.model.scenario import load_scenario
from tests.closed_forms import lumped

SC = load_scenario()


def test_recovers_table5_coefficient_at_325() -> None:
    p = SC.variable.plant(68.0, 0.0)
    res = solve_damping(p, 325.0, [0.31, 0.34, 0.43, 0.97])
    assert list(res.status) == [STATUS_OK] * 4
    np.testing.assert_allclose(res.damping_lb_s_in, [1.059, 1.168, 1.503, 4.251], rtol=0.006)
    np.testing.assert_allclose(stroke_vs_damping(p, 325.0, res.damping_lb_s_in),
                               [0.31, 0.34, 0.43, 0.97], rtol=1e-12)


def test_above_bound_is_reported_not_clipped() -> None:
    """Table 8: 2.25 in at 325 cpm, 80 deg, no weight; the rigid boom gives 1.51 in."""
    p = SC.variable.plant(68.0, 0.0)
    res = solve_damping(p, 325.0, [2.25, 1.75, 0.97])
    assert list(res.status) == [STATUS_ABOVE, STATUS_ABOVE, STATUS_OK]
    assert np.isnan(res.damping_lb_s_in[0]) and np.isnan(res.damping_lb_s_in[1])
    assert res.bound_pp_in[0] == pytest.approx(1.511, abs=5e-4)
    assert list(res.exists) == [False, False, True]
    pts = res.points()
    assert pts[0]["damping_lb_s_in"] == [] and "no damping coefficient" in pts[0]["message"]
    assert "1.511" in pts[0]["message"]
    assert '"above_bound": 2' in dumps(res.summary())


def test_stroke_just_below_the_bound_needs_huge_damping() -> None:
    p = SC.variable.plant(68.0, 35.0)
    b = float(solve_damping(p, 408.0, 0.1).bound_pp_in)
    res = solve_damping(p, 408.0, b * (1 - 1e-6))
    assert res.status[()] == STATUS_OK and res.damping_lb_s_in[()] > 1e3
    assert solve_damping(p, 408.0, b * (1 + 1e-9)).status[()] == STATUS_ABOVE


def test_zero_stroke_is_zero_damping() -> None:
    res = solve_damping(SC.variable.plant(68.0, 0.0), 400.0, 0.0)
    assert res.status[()] == STATUS_ZERO and res.damping_lb_s_in[()] == 0.0


def test_flat_point_stroke_independent_of_damping() -> None:
    """At K = M3 w^2 (undamped beam) H = M1 s^2 / B for every C: say so."""
    p = SC.variable.plant(68.0, 0.0)
    f = float(np.sqrt(p.k / lumped(p).m3) * 60 / (2 * np.pi))
    s = stroke_vs_damping(p, f, [0.1, 1.0, 10.0])
    np.testing.assert_allclose(s, s[0], rtol=1e-9)
    assert solve_damping(p, f, 0.5).status[()] == STATUS_FLAT


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.2])
@pytest.mark.parametrize("f", [100.0, 200.0, 325.0, 408.0, 535.0, 800.0])
@pytest.mark.parametrize("w", [0.0, 35.0])
def test_stroke_is_monotone_in_damping(zeta: float, f: float, w: float) -> None:
    """Checked numerically: S(C) rises from 0 to the rigid limit (so one root, bound = rigid)."""
    p = SC.variable.with_beam_damping_ratio(zeta).plant(68.0, w)
    c = np.logspace(-4, 6, 4001)
    s = stroke_vs_damping(p, f, c)
    assert np.all(np.diff(s) >= -1e-12 * s[1:])
    res = solve_damping(p, f, 0.5 * s[-1])
    assert bool(res.monotone[()])
    assert res.bound_pp_in[()] == pytest.approx(res.rigid_limit_pp_in[()], rel=1e-12)
    assert s[0] < 1e-3 * s[-1] and s[-1] == pytest.approx(res.rigid_limit_pp_in[()], rel=1e-5)


def test_non_monotone_branch_reports_both_roots() -> None:
    """An (unphysical) negative beam damping makes S(C) peak above the rigid limit; the solver
    must then return both coefficients, and the bound is the peak, not the rigid limit."""
    base = SC.variable.plant(68.0, 0.0)
    p = base.with_network(replace(base.network, elements=tuple(
        Dashpot("beam damping", e.a, e.b, -0.4) if isinstance(e, StructuralDamping) else e
        for e in base.network.elements)))
    f = 325.0
    c = np.logspace(-3, 5, 20001)
    s = stroke_vs_damping(p, f, c)
    res0 = solve_damping(p, f, 0.1)
    assert not bool(res0.monotone[()])
    assert res0.bound_pp_in[()] > res0.rigid_limit_pp_in[()]
    assert res0.bound_pp_in[()] == pytest.approx(np.max(s), rel=1e-6)
    target = 0.5 * (res0.bound_pp_in[()] + res0.rigid_limit_pp_in[()])
    res = solve_damping(p, f, target)
    assert res.status[()] == STATUS_TWO
    roots = res.roots(())
    assert len(roots) == 2 and roots[0] < res.damping_at_bound_lb_s_in[()] < roots[1]
    np.testing.assert_allclose(stroke_vs_damping(p, f, roots), target, rtol=1e-9)
    assert solve_damping(p, f, res0.bound_pp_in[()] * 1.001).status[()] == STATUS_ABOVE


@settings(max_examples=100, deadline=None)
@given(c=st.floats(1e-3, 1e4), f=st.floats(160, 900), k=st.floats(20, 150), w=st.floats(0, 70),
       zeta=st.floats(0, 0.1))
def test_roundtrip(c: float, f: float, k: float, w: float, zeta: float) -> None:
    p = SC.variable.with_beam_damping_ratio(zeta).plant(k, w)
    s = float(stroke_vs_damping(p, f, c))
    res = solve_damping(p, f, s)
    if res.status[()] == STATUS_FLAT:
        return
    assert res.status[()] == STATUS_OK
    back = float(res.damping_lb_s_in[()])
    # compare in stroke (C is ill-conditioned near the rigid limit) and in C where well posed
    assert float(stroke_vs_damping(p, f, back)) == pytest.approx(s, rel=1e-9)
    if s < 0.9 * float(res.bound_pp_in[()]):
        assert back == pytest.approx(c, rel=1e-6)


def test_vectorised_shapes() -> None:
    p = SC.variable.plant(68.0, 35.0)
    f = np.array([[325.0], [408.0], [457.0]])
    s = np.array([0.1, 0.2, 0.5, 2.0])
    res = solve_damping(p, f, s)
    assert res.damping_lb_s_in.shape == (3, 4) and res.status.shape == (3, 4)
    assert np.all(res.status[:, -1] == STATUS_ABOVE)
    ok = res.status == STATUS_OK
    np.testing.assert_allclose(stroke_vs_damping(p, f, np.where(ok, res.damping_lb_s_in, 1.0))[ok],
                               np.broadcast_to(s, (3, 4))[ok], rtol=1e-10)


def test_damping_band_brackets_the_inverse() -> None:
    p = SC.variable.plant(68.0, 0.0)
    lo, hi = damping_band(p, 408.0, 0.25, 0.005)
    c = float(solve_damping(p, 408.0, 0.25).damping_lb_s_in[()])
    assert lo < c < hi
    assert float(lo) == pytest.approx(1.153, abs=1e-3)
    assert float(hi) == pytest.approx(1.202, abs=1e-3)
    lo2, hi2 = damping_band(p, 408.0, 1.465, 0.005)  # upper edge above the bound
    assert np.isinf(hi2) and np.isfinite(lo2)


def test_bad_input() -> None:
    p = SC.variable.plant(68.0, 0.0)
    with pytest.raises(InputError):
        solve_damping(p, 325.0, -0.1)
    with pytest.raises(InputError):
        solve_damping(p, 0.0, 0.1)
    with pytest.raises(ValueError):
        solve_damping(SC.constant.plant(68.0, 0.0), 325.0, 0.3)


def test_plot() -> None:
    p = SC.variable.plant(68.0, 0.0)
    fig = solve_damping(p, [325.0, 325.0], [0.31, 2.25]).plot()
    assert len(fig.axes) == 1 and len(fig.axes[0].lines) >= 6


@pytest.mark.parametrize("example", ["hitch_mount", "cylinder_at_housing"])
def test_network_machine_roundtrip(example: str) -> None:
    """The inverse of a machine that is not in the thesis: the coefficient is recovered from
    the stroke its network gives, and the bound is never below a stroke some C reaches."""
    from shakerctl.model.scenario import default_scenario_path

    sc = load_scenario(default_scenario_path().parent / "examples" / f"{example}.toml")
    m = sc.machine(sc.machine_names[0])
    cfg = m.plant(68.0, 35.0)
    f = np.array([325.0, 408.0, 535.0])
    c = np.array([0.7, 2.5, 9.0])
    s = stroke_vs_damping(cfg, f, c)
    res = solve_damping(cfg, f, s)
    assert set(res.status) <= {STATUS_OK, STATUS_TWO}
    for i in range(3):
        assert any(r == pytest.approx(c[i], rel=1e-7) for r in res.roots(i))
    grid = stroke_vs_damping(cfg, f[:, None], np.logspace(-3, 4, 2001))
    assert np.all(res.bound_pp_in >= grid.max(axis=1) * (1 - 1e-9))


def test_thesis_inverse_is_the_closed_form() -> None:
    """Against the thesis's closed form (Eq. 10, ``tests/closed_forms.py``): the stroke the
    found coefficient gives is the target."""
    from tests.closed_forms import frf_variable

    p = SC.variable.plant(68.0, 35.0)
    f = np.array([325.0, 408.0, 457.0, 535.0])
    res = solve_damping(p, f, [0.2, 0.3, 0.4, 0.5])
    om = 2 * np.pi * f / 60
    lp = lumped(p)
    h = frf_variable(om, lp.m1, lp.m2, lp.m3, p.k, res.damping_lb_s_in, lp.c_beam)
    np.testing.assert_allclose(2 * p.crank_throw_in * np.abs(h), [0.2, 0.3, 0.4, 0.5],
                               rtol=1e-10)
