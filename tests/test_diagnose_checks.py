"""Model-free checks, floors and verdicts of the diagnosis (:mod:`.diagnose.checks`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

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
    bound is g widened by two reading standard deviations."""
    rows = [("constant", f, 52.0, 0.0, None, s, _sinusoid(f, s, 1.7))
            for f, s in ((325, 1.5), (408, 2.0), (457, 2.25), (535, 2.5))]
    p = _problem(rows)
    r = checks.accel_ratio(p)
    assert r["n_points"] == 4
    assert r["min"] == pytest.approx(1.7, rel=0.02)  # the readings are quantised
    assert r["max"] == pytest.approx(1.7, rel=0.02)
    assert 1.7 < r["gain_upper_bound"] < 1.7 * math.exp(2 * 0.2)
    assert r["below_one"] == 0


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
    """On the thesis's file the variable machine bounds a gain of the shared chain near 1.3
    (a / (w^2 s / 2) = 1.11 at 60 deg and 325 cpm), the constant machine's readings want
    2-3.4: no common gain explains both, and the JSON says so before any fit (``shakerctl
    diagnose --json``, run once in a fresh process, ``tests/conftest.py``)."""
    doc = thesis_diagnosis.json
    var = doc["variable"]["model_free"]["accel_ratio"]
    con = doc["constant"]["model_free"]["accel_ratio"]
    assert var["min"] == pytest.approx(1.11, abs=0.01)
    assert 1.0 < var["gain_upper_bound"] < 1.4
    assert con["min"] > 1.9 and con["median"] == pytest.approx(2.82, abs=0.02)
    for m in ("constant", "variable"):
        assert doc[m]["model_free"]["shared_gain_upper_bound"] == var["gain_upper_bound"]
        assert doc[m]["verdict"] in ("explained", "unexplained")
        assert doc[m]["floor"]["stroke_rms_in"] >= doc[m]["floor"]["stroke_reading_in"]
        for c in doc[m]["candidates"]:
            assert isinstance(c["at_bound"], list)
    # the closed valve's repeated readings (70, 80, 90 deg) scatter far beyond the gauge
    assert doc["variable"]["floor"]["repeats"]["stroke_sd_in"] > 0.1
    # one chain: both machines carry the same joint gain; a gain as large as the constant
    # machine's readings want leaves readings of the variable one above the model-free bound
    jc, jv = doc["constant"]["joint"], doc["variable"]["joint"]
    assert jc["accel_gain"] == jv["accel_gain"] and jc["kept"] == jv["kept"]
    for m in ("constant", "variable"):
        gains = {c["params"]["accel_gain"] for c in doc[m]["candidates"]
                 if "accel_gain" in c["params"]}
        assert gains <= {jc["accel_gain"]}
    if jc["kept"] and jc["accel_gain"] > var["gain_upper_bound"]:
        assert jv["points_above_bound"] >= 1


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
