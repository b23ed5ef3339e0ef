"""The valve program through resonance (``schedule --runup``): the swept crank, the planner,
the verification and the command.

The thesis's variable machine with K = 68 lb/in: the closed valve's beam resonance is at about
90 cpm (a steady stroke of 13.3 in), the open valve's at about 150 cpm (2.17 in, where every
angle's steady stroke meets); at 408 cpm the closed valve gives 1.43 in.  A run-up from 0 to
408 cpm passes both.
"""

from __future__ import annotations

import hashlib
import json
from functools import cache

import numpy as np
import pytest
from typer.testing import CliRunner

from shakerctl.analyses.schedule.envelope import LpvEnvelope
from shakerctl.analyses.schedule.realisation import configuration, lpv_realisation
from shakerctl.analyses.schedule.runup import RunupProgram, runup, steady_peak
from shakerctl.analyses.schedule.runup_plan import swept_envelope
from shakerctl.analyses.schedule.simulate import SpeedRamp, simulate_linear, simulate_sweep
from shakerctl.cli.app import app
from shakerctl.errors import InputError
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.model.valve import damping_lb_s_in

SC = load_scenario()
VALVE = SC.variable.valve
CLOSED = VALVE.closed_deg
REAL = lpv_realisation(*configuration(SC.variable, 68.0, 0.0))
runner = CliRunner()
KEYS = {"peak_stroke_pp_in", "peak_stroke_pp_in_uncontrolled", "stroke_limit_in", "reachable",
        "smallest_peak_pp_in", "max_rate_deg_s", "rate_limit_deg_s", "model", "program"}


def _crank(f0: float, f1: float, seconds: float, hold: float = 0.0) -> SpeedRamp:
    return SpeedRamp(float(cpm_to_rad_s(f0)), float(cpm_to_rad_s(f1)), seconds, hold)


def _held(crank: SpeedRamp, deg: float) -> np.ndarray:
    t = np.array([0.0, crank.total_s])
    return simulate_sweep(REAL, VALVE, crank, t, np.array([deg, deg])).pp_in


@cache
def _program(limit: float) -> RunupProgram:
    return runup((0.0, 408.0, 5.0), limit, scenario=SC, model="linear")


def test_thesis_resonances_choose_the_test_numbers() -> None:
    closed, at = steady_peak(REAL, VALVE, CLOSED, 30.0, 408.0)
    opened, at_open = steady_peak(REAL, VALVE, 0.0, 30.0, 408.0)
    assert closed == pytest.approx(13.28, abs=0.05) and at == pytest.approx(90.0, abs=2.0)
    assert opened == pytest.approx(2.17, abs=0.02) and at_open == pytest.approx(149.0, abs=3.0)
    assert steady_peak(REAL, VALVE, CLOSED, 408.0, 408.0, n=1)[0] == pytest.approx(1.427, abs=2e-3)


@pytest.mark.parametrize("deg", [0.0, 55.0, 65.0])
def test_constant_speed_is_the_steady_stroke(deg: float) -> None:
    w = float(cpm_to_rad_s(408.0))
    pp = _held(SpeedRamp(w, w, 2.0), deg)
    steady = float(LpvEnvelope(REAL, w).steady_pp_in(damping_lb_s_in(deg, VALVE)))
    # 128 samples a revolution: the gauge reads the sinusoid within 1 - cos(pi/128) = 3e-4
    assert np.all(np.abs(pp / steady - 1.0) < 5e-4)
    t = np.array([0.0, 2.0])
    fixed = simulate_linear(REAL, VALVE, w, t, np.array([deg, deg])).pp_in
    assert np.allclose(pp[:fixed.size], fixed, rtol=1e-6)


@pytest.mark.slow
def test_slow_sweep_reaches_the_steady_peak_fast_sweep_stays_below() -> None:
    steady, _ = steady_peak(REAL, VALVE, CLOSED, 60.0, 130.0)
    slow = float(_held(_crank(60.0, 130.0, 30.0), CLOSED).max())
    fast = float(_held(_crank(60.0, 130.0, 2.0), CLOSED).max())
    assert 0.93 * steady < slow <= 1.001 * steady  # 12.6 of 13.3 in
    assert fast < 0.6 * steady  # 6.7 in
    # the beam's stroke on a coast-down through the same band is lower too
    assert float(_held(_crank(130.0, 60.0, 2.0), CLOSED).max()) < 0.8 * steady


def test_swept_envelope_bounds_the_gauge_and_its_jacobian() -> None:
    crank = _crank(0.0, 408.0, 5.0, 1.0)
    h, n = 0.1, 61
    theta = np.clip(np.linspace(-30.0, 120.0, n), 0.0, CLOSED)
    run = swept_envelope(REAL, VALVE, crank, h, theta, substeps=16, with_jac=True)
    sim = simulate_sweep(REAL, VALVE, crank, np.arange(n) * h, theta)
    # 2|X| bounds the gauge's reading (equal in the steady state)
    assert float(sim.pp_in.max()) <= float(run.pp_in.max()) * 1.005
    assert float(run.pp_in[-1]) == pytest.approx(float(sim.pp_in[-1]), rel=0.05)
    assert run.jac is not None
    for j in (15, 25, 35):  # knots inside (0, closed): the law is smooth there
        d = np.zeros(n)
        d[j] = 1e-3
        up = swept_envelope(REAL, VALVE, crank, h, theta + d, 16).x_beam
        dn = swept_envelope(REAL, VALVE, crank, h, theta - d, 16).x_beam
        fd = (up - dn) / 2e-3
        assert np.max(np.abs(fd - run.jac[:, j])) < 1e-3 * max(np.max(np.abs(fd)), 1e-6)


@pytest.mark.slow
def test_program_meets_a_reachable_limit_and_beats_the_valve_held() -> None:
    res = _program(2.5)
    s = res.summary()
    assert KEYS <= set(s)
    assert s["reachable"] is True and s["smallest_peak_pp_in"] is None
    assert s["peak_stroke_pp_in"] <= 2.5  # about 2.4 in
    assert s["peak_stroke_pp_in_uncontrolled"] > 2.0 * s["peak_stroke_pp_in"]  # about 5.2 in
    # the valve held: 2 to 5 times its steady stroke at the operating speed (1.43 in)
    assert 2.0 < s["peak_stroke_pp_in_uncontrolled"] / s["operating_stroke_pp_in"] < 5.0
    h = float(res.t_knots_s[1] - res.t_knots_s[0])
    assert np.all(np.abs(np.diff(res.valve_deg)) <= 30.0 * h * (1 + 1e-9))
    assert s["max_rate_deg_s"] <= s["rate_limit_deg_s"] * (1 + 1e-9)
    assert np.all(res.valve_deg[res.t_knots_s >= 5.0 - 1e-9] == pytest.approx(CLOSED))
    assert float(res.valve_deg.min()) < CLOSED - 5.0  # opened while passing the resonance
    assert s["constant_machine_peak_pp_in"] > s["peak_stroke_pp_in_uncontrolled"]  # undamped
    assert len(s["program"]["t_s"]) == len(s["program"]["valve_deg"]) == res.t_knots_s.size


@pytest.mark.slow
def test_unreachable_limit_reports_the_smallest_peak() -> None:
    res = _program(1.2)
    s = res.summary()
    assert s["reachable"] is False
    assert 1.2 < s["smallest_peak_pp_in"] == s["peak_stroke_pp_in"] < 1.8  # about 1.6 in
    assert s["smallest_peak_pp_in"] < _program(2.5).peak_stroke_pp_in
    h = float(res.t_knots_s[1] - res.t_knots_s[0])
    assert np.all(np.abs(np.diff(res.valve_deg)) <= 30.0 * h * (1 + 1e-9))


@pytest.mark.slow
def test_coast_down_starts_at_the_operating_setting() -> None:
    res = runup((408.0, 0.0, 5.0), 3.0, scenario=SC, model="linear", hold_s=0.5)
    assert res.valve_deg[0] == pytest.approx(CLOSED)
    assert res.reachable and res.peak_stroke_pp_in <= 3.0
    assert res.peak_stroke_pp_in_uncontrolled > 3.0


@pytest.mark.parametrize("speeds,limit", [((408.0, 408.0, 5.0), 2.0), ((0.0, 408.0, 0.0), 2.0),
                                          ((-5.0, 408.0, 5.0), 2.0), ((0.0, 408.0, 5.0), 0.0)])
def test_bad_input_raises(speeds: tuple[float, float, float], limit: float) -> None:
    with pytest.raises(InputError):
        runup(speeds, limit, scenario=SC)


@pytest.mark.parametrize("args", [
    ["--runup", "0:408"], ["--runup", "a:b:c"], ["--runup", "0:408:-1", "--stroke-limit", "2"],
    ["--runup", "0:408:5"], ["--runup", "408:408:5", "--stroke-limit", "2"],
    ["--runup", "0:408:5", "--stroke-limit", "-1"],
    ["--runup", "0:408:5", "--stroke-limit", "2", "--ramp", "0.3:1.4:2"],
    ["--runup", "0:1e9:5", "--stroke-limit", "2"],
])
def test_cli_bad_runup_exit_2_one_line(args: list[str]) -> None:
    r = runner.invoke(app, ["schedule", *args], env={"COLUMNS": "200"})
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    assert len([ln for ln in r.output.strip().splitlines() if ln.strip()]) == 1, r.output


@pytest.mark.slow
def test_cli_runup_json_and_out(tmp_path) -> None:  # noqa: ANN001
    r = runner.invoke(app, ["schedule", "--runup", "0:408:5", "--stroke-limit", "2.5", "--json",
                            "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert KEYS <= set(s) and s["model"] == "linear" and s["reachable"] is True
    assert s["peak_stroke_pp_in"] == pytest.approx(_program(2.5).peak_stroke_pp_in, rel=1e-6)
    for name in ("runup.csv", "runup.json", "runup.svg"):
        assert (tmp_path / name).is_file()
    assert (tmp_path / "runup.csv").read_text().startswith("t_s,speed_cpm,valve_deg")


def test_cli_ramp_alone_still_required_without_runup() -> None:
    r = runner.invoke(app, ["schedule"], env={"COLUMNS": "200"})
    assert r.exit_code == 2 and "--ramp" in r.output and "--runup" in r.output


@pytest.mark.slow
def test_fitted_scenario_is_verified_in_the_extended_model(tmp_path) -> None:  # noqa: ANN001
    from shakerctl.effects import FluidCompliance
    from shakerctl.model.fitted_toml import FittedModel, FittedSource, saved_text

    sha = hashlib.sha256(SC.data["measured"].read_bytes()).hexdigest()
    var = FittedModel("variable", "fluid_compliance", (FluidCompliance(420.5),),
                      {"fluid_compliance": FluidCompliance(420.5).estimated()},
                      0.035, FittedSource("data.csv", sha))
    out = tmp_path / "fitted.toml"
    out.write_text(saved_text(SC.text, SC.source, out, {"variable": var}), encoding="utf-8")
    res = runup((60.0, 408.0, 5.0), 2.5, scenario=load_scenario(out), hold_s=0.5)
    s = res.summary()
    assert s["model"] == "extended" and s["model_detail"]["effect"] == "fluid_compliance"
    assert s["extended"] is not None and s["linear"] is not None
    ext, lin = s["extended"], s["linear"]
    assert ext["peak_stroke_pp_in"] < ext["peak_stroke_pp_in_uncontrolled"]
    assert lin["peak_stroke_pp_in"] <= 2.5
    assert res.extended is not None and res.extended.pp_in.shape == res.linear.pp_in.shape


def test_correction_is_the_stroke_over_the_bound_per_revolution() -> None:
    """Each envelope step gets its revolution's model stroke over the largest 2|X| of that
    revolution (interpolated between the revolutions' mid times, within [1/4, 4])."""
    from shakerctl.analyses.schedule.runup_plan import SweptRun, correction

    crank = _crank(60.0, 60.0, 3.0)  # 1 revolution a second
    t = np.linspace(0.0, 3.0, 301)
    x = (1.0 + 0.5 * np.floor(t).clip(0, 2)) / 2.0 + 0j  # bound 2|X|: 1, 1.5, 2 by revolution
    mids = np.array([0.5, 1.5, 2.5])
    w = correction(SweptRun(t, x, None), crank, np.array([1.5, 1.5, 20.0]), mids)
    np.testing.assert_allclose(w[t == 0.5], 1.5)
    np.testing.assert_allclose(w[t == 1.5], 1.0)
    np.testing.assert_allclose(w[t == 2.5], 4.0)  # 10, kept at 4
    np.testing.assert_allclose(w[t == 1.0], 1.25)  # halfway between the mid times


@pytest.mark.slow
def test_exact_envelope_reports_an_unreachable_limit_without_corrections(tmp_path) -> None:  # noqa: ANN001
    """A fluid compliance alone (420 lb/in) is planned on its exact Maxwell envelope: the
    limit of 2.5 in cannot be met (measured: smallest peak 3.58 in, held valve 4.20 in), no
    correction is tried, and the verification's peak is at most the planner's bound."""
    from shakerctl.effects import FluidCompliance
    from shakerctl.model.fitted_toml import FittedModel, FittedSource, saved_text
    sha = hashlib.sha256(SC.data["measured"].read_bytes()).hexdigest()
    fc = FluidCompliance(420.5)
    var = FittedModel("variable", "fluid_compliance", (fc,), {fc.name: fc.estimated()}, 0.02,
                      FittedSource("data.csv", sha))
    out = tmp_path / "fitted.toml"
    out.write_text(saved_text(SC.text, SC.source, out, {"variable": var}), encoding="utf-8")
    res = runup((60.0, 408.0, 5.0), 2.5, scenario=load_scenario(out), hold_s=0.5)
    s = res.summary()
    assert s["model"] == "extended" and s["plan_corrections"] == 0
    assert s["reachable"] is False and s["smallest_peak_pp_in"] == s["peak_stroke_pp_in"]
    assert 2.5 < s["peak_stroke_pp_in"] <= s["predicted_peak_pp_in"] * (1 + 1e-3)
    assert s["peak_stroke_pp_in"] < s["peak_stroke_pp_in_uncontrolled"]
