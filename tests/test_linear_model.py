"""The shared linear model: Table 4, limits, state space vs FRF, time vs frequency, energy."""

from __future__ import annotations

import csv
from pathlib import Path

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shakerctl.analyses.inverse import solve_damping
from shakerctl.model.linear import (
    accel_0p_in_s2,
    beam_acceleration,
    plant_frf,
    statespace,
    stroke_pp_in,
)
from shakerctl.model.machine import Configuration
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s
from tests.closed_forms import frf_constant, frf_variable, lumped

DATA = Path(__file__).resolve().parents[1] / "scenarios" / "data"
SC = load_scenario()


def _table4() -> list[dict[str, float]]:
    with (DATA / "kramer1967_theory_constant.csv").open() as fh:
        return [{k: float(v) for k, v in r.items() if k != "source"} for r in csv.DictReader(fh)]


def test_table4_every_point() -> None:
    rows = _table4()
    assert len(rows) == 36
    worst_s = worst_a = 0.0
    for r in rows:
        p = SC.constant.plant(r["spring_lb_in"], r["added_weight_lb"])
        om = cpm_to_rad_s(r["freq_cpm"])
        h = plant_frf(p, om)
        s = float(stroke_pp_in(h, p.crank_throw_in))
        a = float(accel_0p_in_s2(h, om, p.crank_throw_in))
        assert abs(s - r["stroke_pp_in"]) <= 0.01, r
        assert abs(a / r["accel_0p_in_s2"] - 1) <= 0.005, r
        worst_s = max(worst_s, abs(s - r["stroke_pp_in"]))
        worst_a = max(worst_a, abs(a / r["accel_0p_in_s2"] - 1))
    # the inferred M2 (see the scenario's comment) does much better than the tolerance
    assert worst_s < 0.007 and worst_a < 0.001


def test_printed_m2_does_not_reproduce_table4() -> None:
    """The evidence for the scenario's M2 = 0.445: the printed 0.443/0.508 miss Table 4."""
    worst = 0.0
    for r in _table4():
        m2 = 0.443 if r["added_weight_lb"] == 0 else 0.508
        om = cpm_to_rad_s(r["freq_cpm"])
        h = frf_constant(om, 0.268, m2, r["spring_lb_in"])
        worst = max(worst, abs(float(accel_0p_in_s2(h, om, 2.0)) / r["accel_0p_in_s2"] - 1))
    assert worst > 0.03


def test_default_beam_damping_zero_keeps_closed_form() -> None:
    """Beam damping defaults to 0, so Eq. 8 and the C -> inf limit hold exactly."""
    assert SC.constant.beam_damping_ratio == 0 and SC.variable.beam_damping_ratio == 0
    p = SC.constant.plant(52.0, 35.0)
    assert lumped(p).c_beam == 0
    om = cpm_to_rad_s(np.array([325.0, 457.0, 600.0]))
    lp = lumped(p)
    eq8 = -lp.m1 * om**2 / (p.k - om**2 * (lp.m1 + lp.m2))  # x2 / R, Kramer (1967) Eq. 8
    np.testing.assert_allclose(plant_frf(p, om).real, eq8, rtol=1e-13)
    np.testing.assert_allclose(plant_frf(p, om).imag, 0.0, atol=1e-15)


@pytest.mark.parametrize("w", [0.0, 35.0])
def test_damping_limits(w: float) -> None:
    p = SC.variable.plant(68.0, w)
    om = cpm_to_rad_s(np.linspace(100, 800, 71))
    h0 = frf_variable(om, lumped(p).m1, lumped(p).m2, lumped(p).m3, p.k, 1e-9)
    assert np.max(np.abs(h0)) < 1e-8  # C -> 0: the floating boom does not move the beam
    hinf = frf_variable(om, lumped(p).m1, lumped(p).m2, lumped(p).m3, p.k, 1e9)
    rigid = frf_constant(om, lumped(p).m1, lumped(p).m2 + lumped(p).m3, p.k)  # C -> inf: rigid boom
    np.testing.assert_allclose(hinf, rigid, rtol=1e-6)


@pytest.mark.parametrize("zeta", [0.0, 0.04])
@pytest.mark.parametrize("machine", ["constant", "variable"])
def test_statespace_matches_frf(machine: str, zeta: float) -> None:
    m = SC.machine(machine).with_beam_damping_ratio(zeta)
    p = m.plant(68.0, 35.0)
    c = None if machine == "constant" else 1.7
    om = cpm_to_rad_s(np.linspace(120, 800, 57))
    resp = control.frequency_response(statespace(p, c), om)
    h_ss = np.asarray(resp.complex)[0, 0]  # output x_beam, input u
    np.testing.assert_allclose(h_ss, plant_frf(p, om, c), rtol=1e-9)


def _simulate(p: Configuration, c: float | None, f_cpm: float, t_end: float, n: int = 40001):
    om = float(cpm_to_rad_s(f_cpm))
    t = np.linspace(0.0, t_end, n)
    r = p.crank_throw_in
    u, ud, udd = r * np.sin(om * t), r * om * np.cos(om * t), -r * om**2 * np.sin(om * t)
    resp = control.forced_response(statespace(p, c), t, u, return_states=True)
    acc = beam_acceleration(p, np.asarray(resp.states), u, ud, udd, c)
    return t, np.asarray(resp.outputs)[0], acc, om


@pytest.mark.parametrize("machine,c", [("constant", None), ("variable", 2.0)])
def test_time_domain_acceleration_is_second_derivative(machine: str, c: float | None) -> None:
    """beam_acceleration (equations of motion) equals d2x/dt2 of the simulated beam, transient
    included."""
    p = SC.machine(machine).plant(52.0, 0.0)
    t, x, acc, _ = _simulate(p, c, 408.0, 2.0)
    dt = t[1] - t[0]
    fd = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt**2
    scale = np.max(np.abs(acc))
    assert np.max(np.abs(fd - acc[1:-1])) < 2e-3 * scale


@pytest.mark.parametrize("machine,c", [("constant", None), ("variable", 1.5)])
def test_time_domain_steady_state_matches_frequency_domain(machine: str, c: float | None) -> None:
    """Stroke and 0-p acceleration from forced_response agree with 2R|H| and w^2 R |H|."""

    m = SC.machine(machine).with_beam_damping_ratio(0.3)  # fast decay of the beam mode
    p = m.plant(68.0, 0.0)
    f = 457.0
    period = 60.0 / f
    t, x, acc, om = _simulate(p, c, f, 60 * period, 60 * 400 + 1)
    last = slice(-401, None)
    h = plant_frf(p, om, c)
    assert np.ptp(x[last]) == pytest.approx(float(stroke_pp_in(h, p.crank_throw_in)), rel=1e-3)
    assert np.max(np.abs(acc[last])) == pytest.approx(
        float(accel_0p_in_s2(h, om, p.crank_throw_in)), rel=1e-3)


def _power_balance(p: Configuration, c: float | None, om: float) -> tuple[float, float]:
    """Average power the crank puts in, and the power the dashpots dissipate (unit crank
    amplitude), both from the state-space outputs."""
    sys = statespace(p, c)
    resp = control.frequency_response(sys, [om])
    y = dict(zip(sys.output_labels, np.asarray(resp.complex)[:, 0, 0], strict=True))
    s = 1j * om
    x_beam, x_housing = y["x_beam"], y["x_housing"]
    x_slide = y.get("x_slide", x_beam)
    f_crank = -lumped(p).m1 * s**2 * x_housing  # force the crank exerts on the slide (= -M1 x1'')
    p_in = 0.5 * float(np.real(f_crank * np.conj(s * 1.0)))
    rel = 0.0 if c is None else c * abs(s * (x_slide - x_beam)) ** 2
    p_diss = 0.5 * (rel + lumped(p).c_beam * abs(s * x_beam) ** 2)
    return p_in, p_diss


@settings(max_examples=60, deadline=None)
@given(f=st.floats(60, 900), c=st.floats(0.01, 200), k=st.floats(10, 200), w=st.floats(0, 80),
       zeta=st.floats(0, 0.2))
def test_passivity_variable(f: float, c: float, k: float, w: float, zeta: float) -> None:
    """Energy balance: the crank's average power equals the dissipated power and is >= 0."""

    p = SC.variable.with_beam_damping_ratio(zeta).plant(k, w)
    p_in, p_diss = _power_balance(p, c, float(cpm_to_rad_s(f)))
    assert p_in >= -1e-9 * (abs(p_in) + 1.0)
    assert p_in == pytest.approx(p_diss, rel=1e-6, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(f=st.floats(60, 900), k=st.floats(10, 200), w=st.floats(0, 80), zeta=st.floats(0, 0.2))
def test_passivity_constant(f: float, k: float, w: float, zeta: float) -> None:
    p = SC.constant.with_beam_damping_ratio(zeta).plant(k, w)
    om = float(cpm_to_rad_s(f))
    if zeta == 0 and abs(k - (lumped(p).m1 + lumped(p).m2) * om**2) < 1e-6 * k:
        return
    p_in, p_diss = _power_balance(p, None, om)
    assert p_in >= -1e-9 * (abs(p_in) + 1.0)
    assert p_in == pytest.approx(p_diss, rel=1e-6, abs=1e-9)


@settings(max_examples=80, deadline=None)
@given(f=st.floats(60, 900), c=st.floats(1e-3, 1e4), k=st.floats(10, 200), w=st.floats(0, 80),
       zeta=st.floats(0, 0.2))
def test_stroke_bounded_by_rigid_limit(f: float, c: float, k: float, w: float,
                                       zeta: float) -> None:
    """No viscous coefficient gives more stroke than the rigid boom (the inverse's bound)."""

    p = SC.variable.with_beam_damping_ratio(zeta).plant(k, w)
    om = cpm_to_rad_s(f)
    s = float(stroke_pp_in(plant_frf(p, om, c), p.crank_throw_in))
    lp = lumped(p)
    rigid = float(stroke_pp_in(frf_constant(om, lp.m1, lp.m2 + lp.m3, p.k, lp.c_beam),
                               p.crank_throw_in))
    assert s <= rigid * (1 + 1e-9)
    bound = float(solve_damping(p, f, 0.0).bound_pp_in)
    assert bound == pytest.approx(rigid, rel=1e-9)


@pytest.mark.parametrize("example", ["hitch_mount", "cylinder_at_housing"])
def test_network_machine_time_domain(example: str) -> None:
    """A machine that is not in the thesis: its state space is its frequency response, and the
    time-domain acceleration from the equations of motion is the simulated beam's second
    derivative and, in steady state, ``w^2 R |H|``."""
    from shakerctl.model.scenario import default_scenario_path

    sc = load_scenario(default_scenario_path().parent / "examples" / f"{example}.toml")
    cfg = sc.machine(sc.machine_names[0]).plant(68.0, 0.0)
    c = 2.0
    sys_ = statespace(cfg, c)
    assert sys_.output_labels[0] == "x_beam"
    om = cpm_to_rad_s(np.linspace(150, 800, 27))
    h_ss = np.asarray(control.frequency_response(sys_, om).complex)[0, 0]
    np.testing.assert_allclose(h_ss, plant_frf(cfg, om, c), rtol=1e-9)
    f = 408.0
    w = float(cpm_to_rad_s(f))
    t = np.linspace(0.0, 40 * 60.0 / f, 40 * 400 + 1)
    r = cfg.crank_throw_in
    u, ud, udd = r * np.sin(w * t), r * w * np.cos(w * t), -r * w**2 * np.sin(w * t)
    resp = control.forced_response(sys_, t, u, return_states=True)
    x = np.asarray(resp.outputs)[0]
    acc = beam_acceleration(cfg, np.asarray(resp.states), u, ud, udd, c)
    dt = t[1] - t[0]
    fd = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt**2
    assert np.max(np.abs(fd - acc[1:-1])) < 2e-3 * np.max(np.abs(acc))
    eig = np.linalg.eigvals(np.asarray(sys_.A)).real
    if -1.0 / eig.max() < t[-1] / 8:  # settled within the run: the frequency domain
        h = plant_frf(cfg, w, c)
        assert np.max(np.abs(acc[-401:])) == pytest.approx(
            float(accel_0p_in_s2(h, w, r)), rel=2e-3)
