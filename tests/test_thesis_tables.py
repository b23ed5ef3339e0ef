"""Kramer (1967) reproduced: Tables 4, 5-6 and 7, and every measured point."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from shakerctl.analyses.thesis.compare import ThesisComparison, compare_thesis
from shakerctl.io import dumps

DATA = Path(__file__).resolve().parents[1] / "scenarios" / "data"


@pytest.fixture(scope="module")
def thesis() -> ThesisComparison:
    return compare_thesis()


def test_table4(thesis: ThesisComparison) -> None:
    t4 = thesis.table4
    assert len(t4.freq_cpm) == 36
    assert np.all(np.abs(t4.stroke_residual_in) <= 0.01)
    assert np.all(np.abs(t4.accel_rel_residual) <= 0.005)


# ---------------------------------------------------------------- Tables 5-6


def test_tables56_inverse_recovers_printed_coefficients(thesis: ThesisComparison) -> None:
    dc = thesis.damping
    m = dc.has_measured
    assert len(dc.freq_cpm) == 46 and int(np.count_nonzero(m)) == 35
    assert np.all(dc.inverse_status[m] == "ok")
    rel = dc.damping_rel_deviation
    at325 = m & (dc.freq_cpm == 325)
    # at 325 cpm the printed coefficients are recovered to 0.6 %
    assert np.max(np.abs(rel[at325])) < 0.006
    # elsewhere to 6.5 %, and always on the same side: the measured strokes need more damping
    assert np.nanmax(np.abs(rel[m])) < 0.065
    high = m & (dc.freq_cpm > 325)
    assert np.all(rel[high] > 0)
    assert np.all(dc.residual_in[high] > 0)


def test_tables56_every_deviation_reported(thesis: ThesisComparison) -> None:
    summ = thesis.damping.summary()
    rows = summ["rows"]
    assert len(rows) == 46
    for r in rows:
        assert r["explanation"].startswith(f"{r['freq_cpm']:g} cpm")
        if r["stroke_measured_pp_in"] != r["stroke_measured_pp_in"]:  # NaN: Table 2 is lost
            assert "not a measurement" in r["explanation"]
            continue
        assert abs(r["residual_in"] - (r["stroke_measured_pp_in"]
                                       - r["stroke_from_printed_pp_in"])) < 1e-12
        if abs(r["residual_in"]) > 0.005:
            assert not r["consistent_printed"]
            assert "beyond the printed precision" in r["explanation"]
            assert f"{r['apparent_freq_cpm']:.1f} cpm" in r["explanation"]
        else:
            assert r["consistent_printed"]


def test_tables56_disagreeing_points(thesis: ThesisComparison) -> None:
    """Which points disagree beyond the strokes' printed precision (+/- 0.005 in)."""
    dc = thesis.damping
    bad = dc.has_measured & ~dc.consistent_printed
    got = sorted(zip(dc.freq_cpm[bad].tolist(), dc.added_weight_lb[bad].tolist(),
                     dc.valve_deg[bad].tolist(), strict=True))
    assert got == sorted([
        (408, 0, 20), (408, 0, 40), (408, 0, 50), (408, 0, 60),
        (408, 35, 40), (408, 35, 50), (408, 35, 60),
        (457, 0, 20), (457, 35, 0), (457, 35, 20), (457, 35, 40), (457, 35, 50), (457, 35, 60),
    ])
    # ... yet only one of them is off by more than half the 1/32 in gauge resolution
    off = dc.has_measured & ~dc.consistent_resolution
    assert list(zip(dc.freq_cpm[off], dc.added_weight_lb[off], dc.valve_deg[off],
                    strict=True)) == [(457, 35, 60)]
    assert thesis.damping.worst_deviation_in == pytest.approx(0.0191, abs=2e-4)


def test_tables56_apparent_frequency(thesis: ThesisComparison) -> None:
    """The printed coefficients fit the strokes at a lower crank speed, one per group."""
    groups = {(g["freq_cpm"], g["added_weight_lb"]): g for g in thesis.damping.groups}
    for key in ((408.0, 0.0), (408.0, 35.0)):
        g = groups[key]
        assert g["common_freq_exists"] and not g["nominal_in_common_band"]
        assert g["common_freq_lo"] < 400.0 < g["common_freq_hi"] < 404.0
        assert 395.0 < g["apparent_freq_min"] and g["apparent_freq_max"] < 404.0
    g = groups[(457.0, 35.0)]
    assert g["common_freq_exists"] and not g["nominal_in_common_band"]
    assert 433.0 < g["apparent_freq_min"] < g["apparent_freq_max"] < 440.0
    assert 434.0 < g["common_freq_lo"] < 437.0 < g["common_freq_hi"] < 445.0
    assert 489.0 < groups[(498.0, 35.0)]["apparent_freq_min"] < 491.0
    assert 515.0 < groups[(535.0, 35.0)]["apparent_freq_min"] < 516.0
    for key in ((498.0, 35.0), (535.0, 35.0), (325.0, 0.0), (325.0, 35.0)):
        assert groups[key]["nominal_in_common_band"]
    # no constant ratio to the nominal speed fits both the 408 and the 457 groups
    r408 = (groups[(408.0, 35.0)]["common_freq_lo"] / 408, groups[(408.0, 35.0)]["common_freq_hi"]
            / 408)
    r457 = (groups[(457.0, 35.0)]["common_freq_lo"] / 457, groups[(457.0, 35.0)]["common_freq_hi"]
            / 457)
    assert r457[1] < r408[0]
    finding = thesis.damping.finding
    assert "lower frequency" in finding and "No single parameter" in finding


def test_tables56_325_within_thesis_tolerance(thesis: ThesisComparison) -> None:
    dc = thesis.damping
    at325 = dc.has_measured & (dc.freq_cpm == 325)
    assert np.max(np.abs(dc.residual_in[at325])) < 0.0014
    # the excess over the thesis's 0.001 in is within the 3-decimal rounding of the masses
    assert np.all(np.abs(dc.residual_in[at325]) <= 0.001 + dc.mass_rounding_in[at325])


# ---------------------------------------------------------------- Table 7


def test_table7_time_domain(thesis: ThesisComparison) -> None:
    t7 = thesis.table7
    assert len(t7.freq_cpm) == 4
    assert np.all(np.abs(t7.stroke_td_pp_in - t7.stroke_thesis_pp_in) <= 0.03)
    assert np.all(np.abs(t7.stroke_td_pp_in / t7.stroke_frf_pp_in - 1) <= 0.005)
    assert np.all(np.abs(t7.accel_td_0p_in_s2 / t7.accel_frf_0p_in_s2 - 1) <= 0.005)
    assert np.all(t7.settle_change < 1e-6)  # steady state reached
    # the thesis's 1 ms integration sits 0.01-0.02 in below the exact steady state
    assert np.all(t7.stroke_thesis_pp_in <= t7.stroke_td_pp_in)
    np.testing.assert_allclose(t7.damping_lb_s_in, [1.503, 4.251, 0.607, 3.547])


# ---------------------------------------------------------------- measured points


def test_every_measured_point_compared(thesis: ThesisComparison) -> None:
    with (DATA / "kramer1967_measured.csv").open() as fh:
        n = sum(1 for _ in csv.DictReader(fh))
    rows = thesis.measured.rows
    assert len(rows) == n
    keys = {"machine", "freq_cpm", "stroke_measured_pp_in", "stroke_model_pp_in",
            "stroke_thesis_pp_in", "stroke_model_residual_in", "stroke_thesis_residual_in",
            "accel_measured_0p_in_s2", "accel_model_0p_in_s2", "accel_thesis_0p_in_s2"}
    assert all(keys <= set(r) for r in rows)
    const = [r for r in rows if r["machine"] == "constant"]
    assert all(r["thesis_source"] == "Table 4" for r in const)
    # model and the thesis's constant-machine theory agree to its 2-decimal print
    assert max(abs(r["stroke_model_pp_in"] - r["stroke_thesis_pp_in"]) for r in const) < 0.007
    # measured accelerations are 2-3 times the theory (clearance, per the thesis)
    ratios = [r["accel_measured_0p_in_s2"] / r["accel_model_0p_in_s2"] for r in const
              if r["accel_measured_0p_in_s2"] == r["accel_measured_0p_in_s2"]]
    assert 2.0 < min(ratios) and max(ratios) < 3.7


def test_measured_above_bound_flagged(thesis: ThesisComparison) -> None:
    var = {(r["freq_cpm"], r["added_weight_lb"], r["valve_deg"]): r
           for r in thesis.measured.rows if r["machine"] == "variable"}
    r = var[(325.0, 0.0, 80.0)]
    assert r["stroke_measured_pp_in"] == 2.25
    assert r["inverse_status"] == "above_bound"
    assert r["stroke_bound_pp_in"] == pytest.approx(1.511, abs=1e-3)
    assert np.isnan(r["damping_inverse_lb_s_in"]) and "exceeds" in r["note"]
    r = var[(457.0, 35.0, 60.0)]
    assert r["stroke_thesis_pp_in"] == 0.44 and r["thesis_source"] == "Table 7"
    assert r["damping_thesis_lb_s_in"] == 3.547


def test_summary_is_json_and_plot(thesis: ThesisComparison) -> None:
    doc = json.loads(dumps(thesis.summary()))
    assert set(doc) == {"scenario", "headline", "table4", "tables5_6", "table7", "measured"}
    assert doc["headline"]["table4_worst_stroke_error_in"] < 0.01
    fig = thesis.plot()
    assert len(fig.axes) == 4


@pytest.mark.slow
def test_compare_cli(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from shakerctl.cli.app import app

    res = CliRunner().invoke(app, ["compare", "--json", "--section", "table7",
                                   "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["table"] == "Table 7" and doc["worst_stroke_td_vs_thesis_in"] <= 0.03
    assert (tmp_path / "thesis_comparison.svg").is_file()
    rows = list(csv.DictReader((tmp_path / "measured_comparison.csv").open()))
    with (DATA / "kramer1967_measured.csv").open() as fh:
        assert len(rows) == sum(1 for _ in csv.DictReader(fh))
    full = json.loads((tmp_path / "thesis_comparison.json").read_text())
    assert full["table7"] == doc
    assert CliRunner().invoke(app, ["compare", "--section", "nope"]).exit_code == 2
