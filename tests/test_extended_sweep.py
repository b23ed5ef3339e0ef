"""The extended sweep (:mod:`shakerctl.analyses.extended_sweep`): the fitted model's periodic
steady states over a sweep grid against brute-force integration, the linear limit, the
stability of the orbits and the ``sweep`` command's records."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from shakerctl.analyses.extended_sweep import JUMP_RATIO, jumps, run_extended_sweep
from shakerctl.analyses.sweep import RECORD_KEYS, run_sweep
from shakerctl.cli.app import app
from shakerctl.effects import Clearance, FluidCompliance
from shakerctl.model.fitted_toml import FittedModel, FittedSource, saved_text
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers import shooting
from shakerctl.solvers.build import build_model
from shakerctl.solvers.dynamics import fastest_rates
from shakerctl.solvers.steady import linear_guess
from tests import references
from tests.test_steady_state import TOL, TOL_CHAOTIC

SC = load_scenario()
MEAS = SC.measurement
SRC = FittedSource("data.csv", "0" * 64)
CLEAR = FittedModel("variable", "clearance", (Clearance(0.03, 3.0e4),),
                    {"clearance": Clearance(0.03, 3.0e4).estimated()}, 0.05, SRC)
FREQ = np.linspace(300.0, 600.0, 31)


@pytest.fixture(scope="module")
def clearance_sweep():  # type: ignore[no-untyped-def]
    return run_extended_sweep(SC.variable, CLEAR, MEAS, FREQ, [68.0], [0.0],
                              valve_deg=[0.0, 60.0, 80.0])


def test_linear_model_extended_sweep_equals_linear_sweep() -> None:
    for machine, kw in ((SC.variable, {"valve_deg": [0.0, 50.0, 80.0]}), (SC.constant, {})):
        fm = FittedModel(machine.name, "none", (), {}, 0.03, SRC)
        res = run_extended_sweep(machine, fm, MEAS, FREQ, [52.0, 68.0], [0.0, 35.0], **kw)
        lin = run_sweep(machine.with_beam_damping_ratio(0.03), FREQ,
                        [52.0, 68.0], [0.0, 35.0], **kw)
        np.testing.assert_allclose(res.stroke_pp_in, lin.stroke_pp_in, rtol=1e-5)
        np.testing.assert_allclose(res.accel_0p_in_s2, lin.accel_0p_in_s2, rtol=1e-5)
        np.testing.assert_array_equal(res.linear.stroke_pp_in, lin.stroke_pp_in)
        assert res.periodic.all() and not res.jump.any() and res.linear_stable.all()
        assert set(res.method.ravel()) == {"frequency-domain"}
        assert all(s is True for s in res.stable.ravel())


def test_linear_effect_is_periodic_and_stable() -> None:
    fm = FittedModel("variable", "fluid_compliance", (FluidCompliance(400.0),), {}, 0.02, SRC)
    res = run_extended_sweep(SC.variable, fm, MEAS, FREQ, [68.0], [0.0], valve_deg=[0.0, 90.0])
    assert res.periodic.all() and all(s is True for s in res.stable.ravel())
    # the oil spring changes the closed-valve stroke, not the open-valve one much
    d_closed = np.max(np.abs(res.stroke_pp_in[0, 0, 1] / res.linear.stroke_pp_in[0, 0, 1] - 1))
    assert d_closed > 0.05


@pytest.mark.slow
def test_clearance_sweep_against_bruteforce(clearance_sweep) -> None:  # type: ignore[no-untyped-def]
    res = clearance_sweep
    plant = SC.variable.with_beam_damping_ratio(0.05).plant(68.0, 0.0)
    checked = {"shooting": 0, "cycles-median": 0}
    # a periodic point at each of two angles, and a point with no period-1 orbit
    picks = [(0, 2), (2, 20)]
    bad = np.flatnonzero(~res.periodic[0, 0, 1])
    if bad.size:
        picks.append((1, int(bad[0])))
    for m, n in picks:
        c = float(res.linear.damping_lb_s_in[m])  # type: ignore[index]
        chaotic = res.method[0, 0, m, n] == "cycles-median"
        bf = references.bruteforce_steady_state(
            f"extended-sweep-clearance-{m}-{n}", plant, float(FREQ[n]), c, CLEAR.effect, MEAS,
            cycles=24 if chaotic else 4)
        tol = TOL_CHAOTIC if chaotic else TOL
        assert res.stroke_pp_in[0, 0, m, n] == pytest.approx(bf.stroke_pp_in, rel=tol)
        assert res.accel_0p_in_s2[0, 0, m, n] == pytest.approx(bf.accel_0p_raw_in_s2,
                                                               rel=tol)
        checked[str(res.method[0, 0, m, n])] += 1
    assert checked["shooting"] >= 2


@pytest.mark.slow
def test_unstable_orbits_are_marked_unstable(clearance_sweep) -> None:  # type: ignore[no-untyped-def]
    res = clearance_sweep
    st = res.stable
    unstable = np.argwhere(st == False)  # noqa: E712
    assert len(unstable) > 0
    # where the orbit is unstable there is no period-1 steady state: medians over cycles
    for ix in map(tuple, unstable):
        assert not res.periodic[ix] and res.method[ix] == "cycles-median"
        assert res.floquet_max_abs[ix] > 1.0
    assert all(st[ix] is True for ix in map(tuple, np.argwhere(res.periodic)))
    # the shooting itself, on one of them: converged to an orbit with a multiplier outside
    i, j, m, n = map(int, unstable[0])
    c = float(res.linear.damping_lb_s_in[m])  # type: ignore[index]
    plant = SC.variable.with_beam_damping_ratio(0.05).plant(68.0, 0.0)
    model = build_model([plant], np.array([c]), CLEAR.effect)
    om = np.asarray(cpm_to_rad_s([FREQ[n]]), dtype=float)
    g = linear_guess(model, om, MEAS)
    osc, dec = fastest_rates(model, om, g["v_rel_amp"])
    orb = shooting.shoot(model, om, g["state0"], int(shooting.n_steps_each(om, osc, dec)[0]))
    assert orb.converged[0] and not orb.stable[0]
    assert np.abs(np.linalg.eigvals(orb.mono[0])).max() == pytest.approx(
        res.floquet_max_abs[i, j, m, n], rel=1e-6)


def test_jumps_between_neighbours() -> None:
    s = np.array([[1.0, 1.05, 1.05 * JUMP_RATIO * 1.01, 1.3, np.nan, 1.3]])
    assert jumps(s).tolist() == [[False, False, True, False, False, False]]


def test_cli_sweep_of_a_fitted_scenario(tmp_path: Path) -> None:
    out = tmp_path / "fit.toml"
    out.write_text(saved_text(SC.text, SC.source, out, {"variable": CLEAR}), encoding="utf-8")
    res = CliRunner().invoke(app, ["sweep", "--scenario", str(out), "--valve", "0,70",
                                   "--freq", "400:500:5", "--weight", "0", "--json",
                                   "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert len(doc) == 2 * 2 * 5
    assert [d["model"] for d in doc] == ["linear"] * 10 + ["extended"] * 10
    for d in doc:
        assert list(d)[:len(RECORD_KEYS)] == list(RECORD_KEYS)
        assert {"model", "periodic", "stable"} <= set(d)
    assert all(d["phase_deg"] is None for d in doc[10:])
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        "bode_variable_valve_K68_W0_extended.svg", "sweep_variable_extended.csv"]
    # the table at 80 columns: no cell or header cut short
    shown = CliRunner().invoke(app, ["sweep", "--scenario", str(out), "--valve", "0,70",
                                     "--freq", "400:500:5", "--weight", "0"],
                               env={"COLUMNS": "80"})
    assert shown.exit_code == 0, shown.output
    assert all(len(line) <= 80 for line in shown.stdout.splitlines())
    assert "\u2026" not in shown.stdout
    # --model linear and the constant machine without effects: the linear sweep's records
    for args in (["--model", "linear"], ["--machine", "constant"]):
        lin = CliRunner().invoke(app, ["sweep", "--scenario", str(out), "--freq", "400",
                                       "--json", *args])
        assert lin.exit_code == 0, lin.output
        assert all(list(d) == list(RECORD_KEYS) for d in json.loads(lin.stdout))


def test_worker_processes_give_the_one_process_numbers(monkeypatch: pytest.MonkeyPatch) -> None:
    """The grid is solved in chunks over the worker processes; a point's steady state does not
    depend on its chunk, so one process and two give the same numbers, bit for bit."""
    runs = []
    for workers in ("1", "2"):
        monkeypatch.setenv("SHAKERCTL_WORKERS", workers)
        res = run_extended_sweep(SC.variable, CLEAR, MEAS, np.linspace(300, 600, 40),
                                 [68.0], [0.0], valve_deg=[40.0, 70.0])
        runs.append(res)
    a, b = runs
    np.testing.assert_array_equal(a.stroke_pp_in, b.stroke_pp_in)
    np.testing.assert_array_equal(a.accel_0p_in_s2, b.accel_0p_in_s2)
    np.testing.assert_array_equal(a.method, b.method)
