"""Model-free checks, floors and verdicts of the diagnosis (:mod:`.diagnose.checks`)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from shakerctl.analyses.diagnose import checks
from shakerctl.analyses.diagnose.fit import make_problem
from shakerctl.analyses.diagnose.result import groups
from shakerctl.analyses.measured import parse_measured
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s
from tests.fresh import ThesisDiagnosis

SC = load_scenario()
HEAD = "machine,freq_cpm,spring_lb_in,added_weight_lb,valve_deg,stroke_pp_in,accel_0p_in_s2\n"


def _problem(rows: list[tuple[str, float, float, float, float | None, float, float]]):
    text = HEAD + "".join(
        f"{m},{f},{k},{w},{'' if v is None else v},{s},{a}\n" for m, f, k, w, v, s, a in rows)
    data = parse_measured(text, "x.csv")
    (mdata,) = data.machines.values()
    return make_problem(mdata, SC.measurement)


def _sinusoid(freq: float, stroke: float, gain: float = 1.0) -> float:
    w = float(cpm_to_rad_s(freq))
    return gain * w * w * stroke / 2.0


def test_a_sinusoid_reads_its_gain_as_the_ratio() -> None:
    """A pure sinusoid read through a gain g: a / (w^2 s / 2) = g at every point, and the
    bound is g over the periodic minimum 8/pi^2, widened by the family-wise reading
    tolerance (z = 2.24 standard deviations for 4 points)."""
    rows = [("constant", f, 52.0, 0.0, None, s, _sinusoid(f, s, 1.7))
            for f, s in ((325, 1.5), (408, 2.0), (457, 2.25), (535, 2.5))]
    p = _problem(rows)
    r = checks.accel_ratio(p)
    assert r["n_points"] == 4
    assert r["min"] == pytest.approx(1.7, rel=0.02)  # the readings are quantised
    assert r["max"] == pytest.approx(1.7, rel=0.02)
    assert r["tolerance_sigmas"] == pytest.approx(2.2414, abs=1e-4)  # Phi(z) = 1 - 0.05/4
    lo = 1.7 * 0.98 * math.pi**2 / 8
    assert lo < r["gain_upper_bound"] < lo * math.exp(2.2414 * 0.2)
    assert r["below_any_motion"] == 0


def test_the_bang_bang_motion_has_the_least_ratio() -> None:
    """The periodic motion whose acceleration is +-M for half a period each (a parabola per
    half period) reaches a / (w^2 s / 2) = 8/pi^2, the bound's constant, sampled finely."""
    t = np.linspace(0.0, 2.0 * np.pi, 200_001)
    x = np.where(t < np.pi, t * (np.pi - t), (t - np.pi) * (t - 2.0 * np.pi)) / 2.0
    acc = np.gradient(np.gradient(x, t), t)[10:-10]  # w = 1 rad/s
    r = np.max(np.abs(acc)) / ((x.max() - x.min()) / 2.0)
    assert r == pytest.approx(checks.PERIODIC_MIN, rel=1e-3)
    assert checks.PERIODIC_MIN == pytest.approx(0.810569, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)), min_size=1,
                max_size=7))
def test_no_periodic_motion_reads_below_the_periodic_minimum(coeffs) -> None:  # type: ignore[no-untyped-def]
    """Any motion made of the crank's harmonics (random amplitudes of harmonics 1-7) has a
    peak acceleration of at least 8/pi^2 times the sinusoid's w^2 s / 2."""
    t = np.linspace(0.0, 2.0 * np.pi, 8192, endpoint=False)
    x = sum(a * np.cos((n + 1) * t) + b * np.sin((n + 1) * t)
            for n, (a, b) in enumerate(coeffs))
    acc = -sum((n + 1) ** 2 * (a * np.cos((n + 1) * t) + b * np.sin((n + 1) * t))
               for n, (a, b) in enumerate(coeffs))
    span = float(np.max(x) - np.min(x))
    assume(span > 1e-3)
    assert np.max(np.abs(acc)) / (span / 2.0) >= checks.PERIODIC_MIN * (1 - 1e-9)


def test_floor_pools_the_repeated_readings_of_the_closed_valve() -> None:
    """Closed settings (beyond the closure) are one condition: their spread is a floor; other
    readings contribute the reading noise."""
    closed = SC.variable.valve.closed_deg
    rows = [("variable", 408, 68, 0, 70, 2.0, 800), ("variable", 408, 68, 0, 80, 2.5, 800),
            ("variable", 408, 68, 0, 90, 2.25, 800), ("variable", 408, 68, 0, 30, 0.5, 200),
            ("variable", 535, 68, 0, 30, 0.75, 300)]
    p = _problem(rows)
    fl = checks.floor(p, closed)
    s = np.array([2.0, 2.5, 2.25])
    ss = float(np.sum((s - s.mean()) ** 2))
    assert fl["repeats"]["stroke_dof"] == 2
    assert fl["repeats"]["stroke_sd_in"] == pytest.approx(math.sqrt(ss / 2))
    want = math.sqrt((ss + 3 * p.sig_s**2) / 5)
    assert fl["stroke_rms_in"] == pytest.approx(want)
    # without a closure every angle is its own condition: the reading noise alone
    assert checks.floor(p, None)["stroke_rms_in"] == pytest.approx(p.sig_s)
    # identical repeats: accelerations agree exactly, their floor is the reading noise
    assert fl["repeats"]["accel_log_sd"] == pytest.approx(0.0)


def test_verdict_explains_noise_and_names_a_shifted_group() -> None:
    rng = np.random.default_rng(3)
    rows = []
    for f in (325, 408, 457, 535, 600):
        for k in (38, 52, 68):
            s = 1.0 + 0.001 * f + 0.01 * k
            rows.append(("constant", f, k, 0.0, None, round(s * 32) / 32, 1000.0))
    p = _problem(rows)
    model_s = p.stroke + rng.normal(0.0, p.sig_s, p.n)
    model_a = p.accel * np.exp(rng.normal(0.0, 1.0, p.n) * p.sig_a)
    v = checks.verdict(p, model_s, model_a, groups(p))
    assert v["verdict"] == "explained", v
    shifted = model_s - np.where(p.freq == 325, 0.2, 0.0)
    v = checks.verdict(p, shifted, model_a, groups(p))
    assert v["verdict"] == "unexplained"
    assert v["misfit"][0]["group"] == "325 cpm" and v["misfit"][0]["reading"] == "stroke"


@pytest.mark.slow
def test_thesis_file_gain_contradiction_is_reported(thesis_diagnosis: ThesisDiagnosis) -> None:
    """On the thesis's file the variable machine bounds a gain of the shared chain near 1.7
    (a / (w^2 s / 2) = 1.11 at 60 deg and 325 cpm, over the periodic minimum 8/pi^2 and the
    family-wise reading tolerance), while the constant machine's readings want 2-3.4: the
    joint gain the two want together (2.79) is ruled out by the variable machine's readings,
    so the diagnosis says the shared hypothesis fails and reports each machine alone, no
    named gain above its machine's own bound (``shakerctl diagnose --json``, run once in a
    fresh process, ``tests/conftest.py``)."""
    doc = thesis_diagnosis.json
    var = doc["variable"]["model_free"]["accel_ratio"]
    con = doc["constant"]["model_free"]["accel_ratio"]
    assert var["min"] == pytest.approx(1.11, abs=0.01)
    assert 1.5 < var["gain_upper_bound"] < 1.8
    assert con["min"] > 1.9 and con["median"] == pytest.approx(2.82, abs=0.02)
    for m in ("constant", "variable"):
        assert doc[m]["model_free"]["shared_gain_upper_bound"] == var["gain_upper_bound"]
        assert doc[m]["verdict"] in ("explained", "unexplained")
        assert doc[m]["floor"]["stroke_rms_in"] >= doc[m]["floor"]["stroke_reading_in"]
        for c in doc[m]["candidates"]:
            assert isinstance(c["at_bound"], list)
    # the closed valve's repeated readings (70, 80, 90 deg) scatter far beyond the gauge
    assert doc["variable"]["floor"]["repeats"]["stroke_sd_in"] > 0.1
    jc, jv = doc["constant"]["joint"], doc["variable"]["joint"]
    assert jc == jv or {k: v for k, v in jc.items() if not k.startswith(("separate", "points"))} \
        == {k: v for k, v in jv.items() if not k.startswith(("separate", "points"))}
    assert jc["hypothesis"] == "contradicted" and jc["contradicted_by"] == ["variable"]
    assert jc["decision_robust"]  # 2.79 against a bound of 1.69: far beyond the search's 1e-3
    assert jc["fitted_gain"] > var["gain_upper_bound"] and not jc["kept"]
    assert jv["points_above_bound"] >= 1
    # the crank (and its link) is one piece of hardware (the scenario's [diagnose] shared): the
    # clearance the variable machine names, fitted to one value for both, is rejected by the
    # data, and each machine keeps its own
    (sc_,) = doc["constant"]["shared"]
    assert doc["variable"]["shared"] == [sc_]
    assert (sc_["role"], sc_["effect"], sc_["named_by"]) == ("crank_link", "clearance",
                                                               ["variable"])
    assert sc_["hypothesis"] == "contradicted" and sc_["decision_robust"]
    assert sc_["joint_score"] > sc_["separate_score"] + 6.0
    for m in ("constant", "variable"):
        bound = doc[m]["model_free"]["accel_ratio"]["gain_upper_bound"]
        gains = [c["params"]["accel_gain"] for c in doc[m]["candidates"]
                 if "accel_gain" in c["params"]]
        assert gains and max(gains) <= bound * (1 + 1e-12)
        assert doc[m]["joint"]["separate_best_effect"] == doc[m]["best_effect"]


@pytest.mark.slow
def test_fitted_parameters_carry_their_correlations() -> None:
    """A hidden clearance's two fitted parameters: standard errors and their correlation in
    the lmfit manner (symmetric, within [-1, 1]), in the JSON and the fit report."""
    from shakerctl.analyses.diagnose import diagnose
    from tests import diagnose_generator as gen

    ds = gen.from_truth("constant", "clearance", 0)
    md = diagnose(parse_measured(ds.csv_text, "c.csv"), ds.scenario, effects=["clearance"],
                  cv=False)["constant"]
    c = md.candidate("clearance")
    ests = {e.name: e for e in c.estimates}
    if all(e.stderr is not None for e in ests.values()):
        r = c.correlations["gap_in|contact_stiffness_lb_in"]
        assert -1.0 <= r <= 1.0
        assert ests["gap_in"].correl["contact_stiffness_lb_in"] == pytest.approx(
            ests["contact_stiffness_lb_in"].correl["gap_in"])
        assert c.summary()["correlations"] == c.correlations
    assert set(c.summary()["stderr"]) == {"gap_in", "contact_stiffness_lb_in"}


@pytest.mark.slow
def test_a_contradicted_machine_is_diagnosed_as_in_a_file_of_its_own(
        thesis_diagnosis: ThesisDiagnosis) -> None:
    """Where the shared gain fails, "alone" means alone: the constant machine's part of the
    thesis's file diagnosed as a file of its own names the same cause with the same scores,
    bit for bit (only the checks that look across the file's machines differ)."""
    from shakerctl.analyses.diagnose import diagnose
    from shakerctl.analyses.measured import load_measured

    data = load_measured(SC.data["measured"])
    own = diagnose(dataclasses.replace(data, machines={"constant": data.machines["constant"]}),
                   SC).summary()["constant"]
    joint = thesis_diagnosis.json["constant"]
    assert joint["joint"]["hypothesis"] == "contradicted"
    assert own["joint"] is None and own["best_effect"] == joint["best_effect"]
    # the shared crank link's clearance the variable machine names is rejected for both
    assert [f["hypothesis"] for f in joint["shared"]] == ["contradicted"]
    for key in set(own) - {"joint", "model_free", "shared"}:
        assert json.loads(json.dumps(own[key])) == joint[key], key
