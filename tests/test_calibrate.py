"""``shakerctl calibrate``: the valve law fitted to a user's damping or stroke measurements.

The thesis's own coefficients (Kramer (1967) Tables 5-6) give back the scenario's law; a known
law with noise is recovered within its standard errors; strokes made by a known law through
the machine's linear model give a law that makes the same strokes; and the command's JSON,
TOML and error exits hold.
"""

from __future__ import annotations

import json
import re
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from shakerctl.analyses.calibrate import (
    StrokeDamping,
    calibrate_valve,
    load_measurements,
    parse_measurements,
    pick_roots,
    valved_machine,
)
from shakerctl.analyses.inverse import stroke_vs_damping
from shakerctl.cli.app import app
from shakerctl.errors import InputError
from shakerctl.model.params import ValveParams
from shakerctl.model.scenario import default_scenario_path, load_scenario
from shakerctl.model.valve import damping_lb_s_in, fit_law

ROOT = Path(__file__).resolve().parents[1]
TABLES_5_6 = ROOT / "scenarios" / "data" / "kramer1967_damping.csv"
STROKES = ROOT / "scenarios" / "examples" / "valve_strokes.csv"
HITCH = ROOT / "scenarios" / "examples" / "hitch_mount.toml"
DOCS = ROOT / "docs" / "scenario-format.md"
LAW = ("c_floor_lb_s_in", "c_orifice_lb_s_in", "leak_area_frac", "closed_deg")
#: a valve unlike the thesis's: a stiffer floor, a larger orifice term, closing earlier
OTHER = ValveParams(closed_deg=60.0, c_floor_lb_s_in=2.0, c_orifice_lb_s_in=0.05,
                    leak_area_frac=0.04)


def run(*args: str) -> tuple[int, str, str]:
    res = CliRunner().invoke(app, ["calibrate", *args], env={"COLUMNS": "80"})
    return res.exit_code, res.stdout, res.stderr


def write_csv(path: Path, header: str, rows: list[tuple[float, ...]]) -> Path:
    path.write_text(header + "\n" + "".join(",".join(f"{v!r}" for v in r) + "\n"
                                            for r in rows), encoding="utf-8")
    return path


# -- (a) the thesis's coefficients -----------------------------------------------------------

@pytest.mark.parametrize("fit_closed", [False, True], ids=["closed fixed", "closed fitted"])
def test_tables_5_6_give_back_the_scenario_law(fit_closed: bool) -> None:
    """The scenario's law was fitted to Tables 5-6: the command recovers it, well inside the
    standard errors (to 1e-4 relative: both are the same least squares in ln C)."""
    sc = load_scenario()
    res = calibrate_valve(load_measurements(TABLES_5_6), valved_machine(sc),
                          fit_closed=fit_closed)
    scen = sc.variable.valve
    assert res.fit.n_points == 46
    assert res.fit.rms_log == pytest.approx(0.3330, abs=5e-4)
    for p in res.fit.params:
        assert p.stderr is not None and p.stderr > 0
        assert abs(p.value - getattr(scen, p.name)) < 0.01 * p.stderr, p.name
        assert p.value == pytest.approx(getattr(scen, p.name), rel=1e-4), p.name
    # the standard errors: the closure is pinned to a few degrees, the orifice term loosely
    err = {p.name: p.stderr for p in res.fit.params}
    if fit_closed:
        assert err["closed_deg"] == pytest.approx(3.12, abs=0.02)
        assert err["c_orifice_lb_s_in"] / scen.c_orifice_lb_s_in == pytest.approx(0.82, abs=0.02)
        assert res.fit.correlation["c_orifice_lb_s_in|closed_deg"] > 0.9
    else:
        assert err["c_floor_lb_s_in"] == pytest.approx(0.0624, abs=5e-4)
    assert not any(res.fit.at_bound)


# -- (b) a known law with noise ----------------------------------------------------------------

@pytest.mark.parametrize("fit_closed", [False, True], ids=["closed fixed", "closed fitted"])
def test_synthetic_law_recovered_within_its_standard_errors(fit_closed: bool) -> None:
    """A known law, 3 readings every 5 deg from 0 to 65, 10 % log-normal scatter, 8 seeds:
    every parameter within 3.5 standard errors of the truth, and the standard errors honest
    (the rms of the z-scores near 1; over 40 seeds it is 0.9-1.0, the largest |z| 3.3)."""
    th = np.repeat(np.arange(0.0, 66.0, 5.0), 3)
    start = replace(ValveParams(), closed_deg=60.0 if not fit_closed else 65.0)
    z = []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        c = damping_lb_s_in(th, OTHER) * np.exp(0.1 * rng.standard_normal(th.size))
        fit = fit_law(th, c, start, fit_closed=fit_closed)
        assert fit.rms_log == pytest.approx(0.1, rel=0.35)
        assert not any(fit.at_bound)
        for p in fit.params:
            assert p.stderr is not None
            z.append((p.value - getattr(OTHER, p.name)) / p.stderr)
    z_arr = np.array(z)
    assert np.abs(z_arr).max() < 3.5, z_arr
    assert 0.6 < np.sqrt(np.mean(z_arr**2)) < 1.4
    assert np.mean(np.abs(z_arr) < 2.0) > 0.85


def test_parameter_at_a_bound_is_flagged() -> None:
    """Damping flat in the angle (1.5 lb-s/in, 1 % scatter): no orifice term; c_orifice runs
    to its lower bound and the leak to its upper one, both flagged, without standard errors."""
    th = np.linspace(0.0, 60.0, 13)
    c = 1.5 * np.exp(0.01 * np.random.default_rng(0).standard_normal(th.size))
    fit = fit_law(th, c, ValveParams())
    flagged = dict(zip([p.name for p in fit.params], fit.at_bound, strict=True))
    assert flagged == {"c_floor_lb_s_in": False, "c_orifice_lb_s_in": True,
                       "leak_area_frac": True}
    assert [p.stderr is None for p in fit.params] == [False, True, True]
    assert fit.valve.c_floor_lb_s_in == pytest.approx(1.5, rel=5e-3)


# -- (c) strokes through the machine's model ---------------------------------------------------

def _strokes(valve: ValveParams) -> list[tuple[float, ...]]:
    sc = load_scenario()
    rows = []
    for w in (0.0, 35.0):
        plant = sc.variable.plant(68.0, w)
        for f in (325.0, 408.0, 457.0, 498.0, 535.0):
            for a in (0.0, 20.0, 40.0, 50.0, 55.0, 60.0, 65.0):
                s = float(stroke_vs_damping(plant, f, damping_lb_s_in(a, valve)))
                rows.append((a, f, 68.0, w, s))
    return rows


def test_stroke_round_trip(tmp_path: Path) -> None:
    """Strokes made by a known law are inverted, fitted, and made again by the fitted law."""
    true = replace(load_scenario().variable.valve, c_floor_lb_s_in=1.2,
                   c_orifice_lb_s_in=0.02, leak_area_frac=0.03)
    rows = _strokes(true) + [(80.0, 325.0, 68.0, 0.0, 2.25)]  # above any C's stroke
    path = write_csv(tmp_path / "s.csv", "valve_deg,freq_cpm,spring_lb_in,added_weight_lb,"
                     "stroke_pp_in", rows)
    res = calibrate_valve(load_measurements(path), valved_machine(load_scenario()))
    pts = res.points
    used = [p for p in pts if p["status"] == "used"]
    assert len(used) == len(rows) - 1
    for p in used:
        assert p["stroke_model_pp_in"] == pytest.approx(p["stroke_pp_in"], rel=1e-5)
    for name in LAW[:3]:
        assert getattr(res.valve, name) == pytest.approx(getattr(true, name), rel=1e-4)
    last = pts[-1]
    assert last["status"] == "no_root" and last["log_residual"] is None
    assert last["stroke_bound_pp_in"] == pytest.approx(1.511, abs=0.001)
    assert "largest stroke any gives here is 1.511 in" in last["message"]


def test_thesis_strokes_example() -> None:
    """The thesis's measured strokes: 12 of 48 are above any coefficient's stroke (the
    70-90 deg readings the thesis calls erratic); the other 36 give a law near Tables 5-6's."""
    sc = load_scenario()
    res = calibrate_valve(load_measurements(STROKES), valved_machine(sc))
    s = res.summary()
    assert (s["n_rows"], s["n_used"], s["n_no_root"]) == (48, 36, 12)
    assert {p["valve_deg"] for p in res.points if p["status"] == "no_root"} <= {70, 80, 90}
    scen = sc.variable.valve
    for p in res.fit.params:
        assert p.stderr is not None
        assert abs(p.value - getattr(scen, p.name)) < 2 * p.stderr, p.name


def test_two_roots_keep_the_branch_on_the_law() -> None:
    """Of two roots, the one nearer (in ln C) to the law fitted to the single-root points."""
    v = ValveParams()
    th = np.array([0.0, 20.0, 40.0, 50.0, 60.0, 60.0])
    on_law = damping_lb_s_in(th, v)
    c = on_law.copy()
    alt = np.full(th.size, np.nan)
    c[-1], alt[-1] = 0.05, on_law[-1]  # the smaller root far below the law
    c[-2], alt[-2] = on_law[-2], 400.0  # the larger root far above it
    status = np.array(["ok"] * 4 + ["two_roots"] * 2)
    sd = StrokeDamping(c, alt, np.full(th.size, 2.0), status, ("",) * th.size)
    np.testing.assert_allclose(pick_roots(th, sd, v), on_law, rtol=1e-6)


# -- (d) the command ---------------------------------------------------------------------------

def test_json_keys() -> None:
    code, out, _ = run(str(TABLES_5_6), "--json")
    assert code == 0
    s = json.loads(out)
    assert {"machine", "section", "data", "mode", "law", "n_rows", "n_used", "n_no_root",
            "params", "fixed", "correlations", "rms_log_residual", "valve", "points"} <= set(s)
    assert [p["name"] for p in s["params"]] == list(LAW[:3])
    assert set(s["params"][0]) == {"name", "value", "stderr", "min", "max", "at_bound"}
    assert set(s["points"][0]) >= {"line", "valve_deg", "damping_lb_s_in",
                                   "damping_model_lb_s_in", "log_residual", "status"}
    assert s["section"] == "variable.valve" and s["fixed"]["closed_deg"] == 69.2752


def _replace_table(text: str, section: str, fragment: str) -> str:
    """``text`` with its ``[section]`` table swapped for ``fragment``."""
    head = f"[{section}]"
    start = text.index(head)
    nxt = re.search(r"^\[", text[start + len(head):], flags=re.M)
    end = start + len(head) + nxt.start() if nxt else len(text)
    return text[:start] + fragment + "\n" + text[end:]


def test_out_toml_loads_back(tmp_path: Path) -> None:
    out = tmp_path / "valve.toml"
    code, stdout, _ = run(str(STROKES), "--fit-closed", "--out", str(out), "--json")
    assert code == 0
    fitted = json.loads(stdout)["valve"]
    frag = out.read_text(encoding="utf-8")
    assert tomllib.loads(frag)["variable"]["valve"] == pytest.approx(fitted)
    assert not list(tmp_path.glob(".*.tmp"))  # written through a temporary file
    scen = tmp_path / "scenario.toml"
    base = default_scenario_path()
    text = _replace_table(base.read_text(encoding="utf-8"), "variable.valve", frag)
    scen.write_text(text.replace('"data/', f'"{base.parent}/data/'), encoding="utf-8")
    back = load_scenario(scen).variable.valve
    assert back == ValveParams(**fitted)


def test_network_machine_writes_its_own_table(tmp_path: Path) -> None:
    out = tmp_path / "hitch_valve.toml"
    code, stdout, _ = run(str(TABLES_5_6), "--scenario", str(HITCH), "--out", str(out))
    assert code == 0, stdout
    frag = out.read_text(encoding="utf-8")
    assert "[machines.hitch.valve]" in frag
    scen = tmp_path / "hitch.toml"
    scen.write_text(_replace_table(HITCH.read_text(encoding="utf-8"), "machines.hitch.valve",
                                   frag), encoding="utf-8")
    back = load_scenario(scen).networks["hitch"].valve
    assert back is not None
    assert back.c_floor_lb_s_in == pytest.approx(0.8165, rel=1e-3)
    # strokes are inverted through the machine's own network: the hitch's compliance gives
    # another law than the thesis's rigid frame from the same strokes
    code, out_h, err = run(str(STROKES), "--scenario", str(HITCH), "--json")
    assert code == 0, err
    code, out_v, err = run(str(STROKES), "--json")
    assert code == 0, err
    hitch, thesis = json.loads(out_h), json.loads(out_v)
    assert (hitch["machine"], hitch["section"]) == ("hitch", "machines.hitch.valve")
    floor = {d["machine"]: next(q["value"] for q in d["params"] if q["name"] == "c_floor_lb_s_in")
             for d in (hitch, thesis)}
    assert abs(floor["hitch"] / floor["variable"] - 1.0) > 0.05, floor


def test_table_fits_80_columns_and_plot_is_written(tmp_path: Path) -> None:
    svg = tmp_path / "law.svg"
    code, out, _ = run(str(STROKES), "--fit-closed", "--plot", str(svg))
    assert code == 0
    assert "…" not in out
    # every line within 80 columns but the one naming the written file (a path is not wrapped)
    assert max(len(line) for line in out.splitlines() if not line.startswith("wrote")) <= 80
    assert "no root" in out and "line 7: no damping coefficient gives 1.62 in" in out
    assert svg.read_bytes().lstrip().startswith(b"<?xml")


@pytest.mark.parametrize(("text", "where"), [
    ("valve_deg,damping\n0,1.0\n", "line 1: column 'damping_lb_s_in': missing column"),
    ("valve_deg,damping_lb_s_in\n0,1.0\n20,abc\n", "line 3: column 'damping_lb_s_in': not a"),
    ("valve_deg,damping_lb_s_in\n0,1.0\n20,-1.5\n", "line 3: column 'damping_lb_s_in': must "
                                                    "not be negative"),
    ("valve_deg,damping_lb_s_in\n0,1.0\n95,2.0\n", "line 3: column 'valve_deg': 95 deg is "
                                                   "outside the valve's travel"),
    ("valve_deg,damping_lb_s_in\n0,1.0\n,2.0\n", "line 3: column 'valve_deg': a value is"),
    ("valve_deg,freq_cpm,spring_lb_in,added_weight_lb\n0,325,68,0\n",
     "line 1: column 'damping_lb_s_in': missing column"),
    ("valve_deg,damping_lb_s_in\n0,1.0\n20,1.1\n", "2 usable point(s) for 3 parameters"),
    ("", "line 1: empty file"),
])
def test_bad_input_one_line_exit_2(tmp_path: Path, text: str, where: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    code, out, err = run(str(path))
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"shakerctl: error: {path}")
    assert where in err


def test_parse_names_file_line_and_column() -> None:
    with pytest.raises(InputError, match=r"^u\.csv, line 4: column 'stroke_pp_in'"):
        parse_measurements("valve_deg,freq_cpm,spring_lb_in,added_weight_lb,stroke_pp_in\n"
                           "0,325,68,0,0.3\n20,325,68,0,0.3\n40,325,68,0,x\n", "u.csv")


def test_docs_worked_example_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """The worked example of docs/scenario-format.md: its command and output are the real ones."""
    monkeypatch.chdir(ROOT)
    text = DOCS.read_text(encoding="utf-8")
    section = text[text.index("## Calibrating the valve law"):]
    block = re.search(r"```console\n\$ shakerctl (.*?)\n(.*?)```", section, flags=re.S)
    assert block is not None
    args = block.group(1).split()
    res = CliRunner().invoke(app, args, env={"COLUMNS": "80"}, catch_exceptions=False)
    assert res.exit_code == 0
    strip = "\n".join(line.rstrip() for line in res.stdout.strip().splitlines())
    assert strip == "\n".join(line.rstrip() for line in block.group(2).strip().splitlines())
