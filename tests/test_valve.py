"""The valve law: geometry, monotonicity, limits, and its calibration to Tables 5-6."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from shakerctl.model.params import ValveParams
from shakerctl.model.scenario import load_scenario
from shakerctl.model.valve import (
    closed_damping_lb_s_in,
    damping_lb_s_in,
    fit_law,
    open_area_fraction,
    open_damping_lb_s_in,
    valve_deg_for_damping,
)

DATA = Path(__file__).resolve().parents[1] / "scenarios" / "data" / "kramer1967_damping.csv"


def _table56() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rows = list(csv.DictReader(DATA.open()))
    return tuple(np.array([float(r[k]) for r in rows])  # type: ignore[return-value]
                 for k in ("valve_deg", "damping_lb_s_in", "freq_cpm", "added_weight_lb"))


def test_area_fraction_closed_forms() -> None:
    # fully open, fully closed, and the lens at half offset: (2 acos(1/2) - sqrt(3)/2) / pi
    a = open_area_fraction([0.0, 32.5, 65.0, 80.0], closed_deg=65.0)
    expected_half = (2 * np.arccos(0.5) - np.sqrt(3) / 2) / np.pi
    np.testing.assert_allclose(a, [1.0, expected_half, 0.0, 0.0], atol=1e-12)


@given(st.floats(0, 89), st.floats(0.01, 1.0))
def test_damping_grows_as_valve_closes(theta: float, dtheta: float) -> None:
    v = load_scenario().variable.valve
    assert damping_lb_s_in(theta + dtheta, v) >= damping_lb_s_in(theta, v)


def test_damping_limits_finite() -> None:
    v = load_scenario().variable.valve
    c_open, c_closed = open_damping_lb_s_in(v), closed_damping_lb_s_in(v)
    # open: c_floor + c_orifice / (1 + leak)^2 ; closed: c_floor + c_orifice / leak^2
    assert c_open == pytest.approx(v.c_floor_lb_s_in + v.c_orifice_lb_s_in
                                   / (1 + v.leak_area_frac) ** 2, rel=1e-12)
    assert c_closed == pytest.approx(v.c_floor_lb_s_in + v.c_orifice_lb_s_in
                                     / v.leak_area_frac**2, rel=1e-12)
    assert np.isfinite(c_closed)
    assert float(damping_lb_s_in(90.0, v)) == pytest.approx(c_closed)


def test_inverse_roundtrip() -> None:
    v = load_scenario().variable.valve
    theta = np.linspace(0.0, v.closed_deg, 50)
    back = valve_deg_for_damping(damping_lb_s_in(theta, v), v)
    np.testing.assert_allclose(back, theta, atol=0.05)


def test_calibration_reproduces_scenario_and_reports_residuals() -> None:
    """The default scenario's valve parameters are the least-squares fit to Tables 5-6."""
    th, c, f, w = _table56()
    scen = load_scenario().variable.valve
    start = replace(ValveParams(), area_exponent=scen.area_exponent)
    cal = fit_law(th, c, start, fit_closed=True)
    for name in ("c_floor_lb_s_in", "c_orifice_lb_s_in", "leak_area_frac", "closed_deg"):
        assert getattr(cal.valve, name) == pytest.approx(getattr(scen, name), rel=2e-3), name
    # residuals are reported, not hidden: 46 points, rms ln-residual 0.333
    assert cal.n_points == 46
    assert cal.rms_log == pytest.approx(0.333, abs=0.002)
    assert not any(cal.at_bound)
    # the fit passes the closed-valve points (70 deg, 28.6 and 28.4 lb-s/in) within 1 %
    closed = th == 70
    np.testing.assert_allclose(damping_lb_s_in(th[closed], cal.valve), 28.5, rtol=0.01)
    assert all(p.stderr is not None and p.stderr > 0 for p in cal.params)
