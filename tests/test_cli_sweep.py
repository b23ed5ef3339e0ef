"""``shakerctl sweep``: exit codes, the JSON contract, resonance reporting, files written."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from shakerctl.analyses.sweep import RECORD_KEYS, run_sweep
from shakerctl.cli.app import app
from shakerctl.model.scenario import load_scenario
from shakerctl.model.valve import damping_lb_s_in
from tests.closed_forms import lumped

KEYS = ["machine", "freq_cpm", "spring_lb_in", "added_weight_lb", "valve_deg",
        "damping_lb_s_in", "stroke_pp_in", "accel_0p_in_s2", "phase_deg", "model", "periodic",
        "stable"]
SC = load_scenario()


def run(*args: str) -> object:
    return CliRunner().invoke(app, ["sweep", *args])


def _json(*args: str) -> list[dict[str, object]]:
    res = run(*args, "--json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert isinstance(doc, list)
    return doc


def test_default_runs_and_prints_a_table() -> None:
    res = run()
    assert res.exit_code == 0, res.output
    assert "variable-stroke machine" in res.stdout and "9814 grid points" in res.stdout


def test_json_keys_exactly_variable() -> None:
    doc = _json("--freq", "325,408", "--damping", "1.059,4.251", "--weight", "0")
    assert len(doc) == 4
    assert all(list(d) == KEYS for d in doc)
    assert tuple(KEYS) == RECORD_KEYS
    d = doc[0]
    assert d["model"] == "linear" and d["periodic"] is True and d["stable"] is None
    assert d["machine"] == "variable" and d["valve_deg"] is None
    assert d["spring_lb_in"] == 68.0 and d["damping_lb_s_in"] == 1.059
    assert d["stroke_pp_in"] == pytest.approx(0.3087, abs=1e-4)
    assert d["accel_0p_in_s2"] == pytest.approx(
        d["stroke_pp_in"] / 2 * (325 * 2 * np.pi / 60) ** 2, rel=1e-12)
    assert -180 < d["phase_deg"] <= 180


def test_json_constant_machine_table4_point() -> None:
    doc = _json("--machine", "constant", "--freq", "325", "--spring", "38", "--weight", "0")
    assert len(doc) == 1 and list(doc[0]) == KEYS
    assert doc[0]["damping_lb_s_in"] is None and doc[0]["valve_deg"] is None
    assert abs(doc[0]["stroke_pp_in"] - 1.58) <= 0.01
    assert abs(doc[0]["accel_0p_in_s2"] / 912 - 1) <= 0.005


def test_constant_default_grid_is_scenario_grid() -> None:
    doc = _json("--machine", "constant", "--freq", "325")
    assert len(doc) == 6
    assert sorted({d["spring_lb_in"] for d in doc}) == [38.0, 52.0, 68.0]


def test_resonance_reported_never_inf() -> None:
    p = SC.constant.plant(38.0, 0.0)
    f_res = float(np.sqrt(p.k / (lumped(p).m1 + lumped(p).m2)) * 60 / (2 * np.pi))
    doc = _json("--machine", "constant", "--spring", "38", "--weight", "0",
                "--freq", f"{f_res!r},{f_res * (1 + 2e-7)!r},325")
    assert [d.get("resonance") for d in doc] == [True, True, None]
    for d in doc[:2]:
        assert list(d) == [*KEYS, "resonance"]
        assert d["stroke_pp_in"] is None and d["accel_0p_in_s2"] is None
        assert d["phase_deg"] is None
    assert "resonance" not in doc[2] and doc[2]["stroke_pp_in"] > 0
    res = run("--machine", "constant", "--spring", "38", "--weight", "0", "--freq", f"{f_res!r}")
    assert res.exit_code == 0 and "RESONANCE" in res.stdout and "inf" not in res.stdout


def test_valve_angles_go_through_valve_law() -> None:
    doc = _json("--valve", "0,40,60", "--weight", "35", "--freq", "325")
    expect = damping_lb_s_in(np.array([0.0, 40.0, 60.0]), SC.variable.valve)
    assert [d["valve_deg"] for d in doc] == [0.0, 40.0, 60.0]
    np.testing.assert_allclose([d["damping_lb_s_in"] for d in doc], expect, rtol=1e-12)
    strokes = [d["stroke_pp_in"] for d in doc]
    assert strokes == sorted(strokes)  # closing the valve raises the stroke


def test_freq_units() -> None:
    cpm = _json("--freq", "300:600:4", "--damping", "2", "--weight", "0")
    hz = _json("--freq", "5:10:4hz", "--damping", "2", "--weight", "0")
    rad = _json("--freq", f"{300 * 2 * np.pi / 60!r}rad/s", "--damping", "2", "--weight", "0")
    assert [d["freq_cpm"] for d in cpm] == pytest.approx([300, 400, 500, 600])
    assert [d["freq_cpm"] for d in hz] == pytest.approx([300, 400, 500, 600])
    assert rad[0]["freq_cpm"] == pytest.approx(300)
    assert hz[1]["stroke_pp_in"] == pytest.approx(cpm[1]["stroke_pp_in"], rel=1e-12)


@pytest.mark.parametrize("text", ["325rpm", "325 RPM", "325cpm"])
def test_freq_rpm_is_cpm(text: str) -> None:
    doc = _json("--freq", text, "--damping", "2", "--weight", "0")
    assert [d["freq_cpm"] for d in doc] == pytest.approx([325])


def test_freq_rpm_range() -> None:
    rpm = _json("--freq", "300:500:5rpm", "--damping", "2", "--weight", "0")
    cpm = _json("--freq", "300:500:5", "--damping", "2", "--weight", "0")
    assert [d["freq_cpm"] for d in rpm] == pytest.approx([300, 350, 400, 450, 500])
    assert [d["stroke_pp_in"] for d in rpm] == [d["stroke_pp_in"] for d in cpm]


def test_unit_on_every_value_names_where_the_unit_goes() -> None:
    res = run("--freq", "325rpm,408rpm", "--json")
    assert res.exit_code == 2 and res.stdout == ""
    assert "give the unit once, after the last value (325,408rpm" in " ".join(res.stderr.split())


@pytest.mark.parametrize(("text", "cpm"), [("408", 408.0), ("408rpm", 408.0),
                                           ("408 CPM", 408.0), ("6.8hz", 408.0),
                                           ("10rad/s", 10 * 60 / (2 * np.pi))])
def test_one_speed_freq_takes_the_grid_suffixes(text: str, cpm: float) -> None:
    """``schedule --freq`` and ``control --freq``: one crank speed, the sweep's units."""
    from shakerctl.cli.common import freq_value

    assert freq_value(text) == pytest.approx(cpm, rel=1e-12)


def test_one_speed_freq_refuses_what_it_cannot_read() -> None:
    res = CliRunner().invoke(app, ["schedule", "--ramp", "0.3:1.2:2", "--freq", "408x"])
    assert res.exit_code == 2 and "--freq" in res.output and "408x" in res.output


def test_freq_help_lists_every_suffix() -> None:
    res = CliRunner().invoke(app, ["sweep", "--help"], env={"COLUMNS": "200"})
    text = " ".join(res.output.replace("│", " ").split())
    assert all(s in text for s in ("cpm", "rpm", "hz", "rad/s"))


@pytest.mark.parametrize("args", [
    ["--freq", "100:800"], ["--freq", "abc"], ["--freq", "0,100"], ["--freq", "-5:10:3"],
    ["--machine", "hybrid"], ["--damping", "1", "--valve", "20"],
    ["--machine", "constant", "--damping", "1"], ["--spring", "0"], ["--weight", "-35"],
    ["--damping", "x"], ["--valve", "120"], ["--fig-format", "gif"],
])
def test_bad_values_exit_2(args: list[str]) -> None:
    res = run(*args, "--json")
    assert res.exit_code == 2, (args, res.output)
    assert "Traceback" not in res.output and res.stdout == ""
    assert res.stderr.startswith("shakerctl: error:")


def test_out_writes_csv_and_plots(tmp_path: Path) -> None:
    res = run("--freq", "100:800:71", "--damping", "0.5,2,8", "--out", str(tmp_path),
              "--fig-format", "svg,png")
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader((tmp_path / "sweep_variable.csv").open()))
    assert len(rows) == 71 * 3 * 2
    assert list(rows[0]) == [*KEYS, "resonance"]
    for w in ("0", "35"):
        assert (tmp_path / f"bode_variable_damping_K68_W{w}.svg").read_text().startswith("<?xml")
        assert (tmp_path / f"bode_variable_damping_K68_W{w}.png").read_bytes()[:4] == b"\x89PNG"


def test_grid_is_fully_vectorised_and_shaped() -> None:
    f = np.linspace(100, 800, 50)
    r = run_sweep(SC.variable, f, [38, 68], [0, 35, 70], damping_lb_s_in=[0.5, 1, 2, 4])
    assert r.shape == (2, 3, 4, 50) and r.size == 1200
    recs = r.records()
    assert len(recs) == 1200 and recs[-1]["freq_cpm"] == 800 and recs[-1]["spring_lb_in"] == 68
    p = SC.variable.plant(38.0, 70.0)
    from shakerctl.analyses.inverse import stroke_vs_damping

    np.testing.assert_allclose(r.stroke_pp_in[0, 2, 1], stroke_vs_damping(p, f, 1.0), rtol=1e-12)
