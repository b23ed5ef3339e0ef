"""Scenario files: the embedded default, and validation of a user's file (library and CLI)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from shakerctl.cli.app import app
from shakerctl.errors import InputError
from shakerctl.model.scenario import default_scenario_path, load_scenario
from tests.closed_forms import lumped

DEFAULT = default_scenario_path()


def test_default_scenario_loads() -> None:
    sc = load_scenario()
    masses = {m: {b.name: b.mass_lb_s2_in for b in sc.machine(m).network.bodies}
              for m in ("constant", "variable")}
    assert masses == {"constant": {"housing": 0.268, "boom": 0.445},
                      "variable": {"housing": 0.268, "slide": 0.228, "rod": 0.272}}
    assert sc.constant.crank_throw_in == 2.0
    assert sc.variable_grid.spring_lb_in == (68.0,)
    assert sc.constant_grid.spring_lb_in == (38.0, 52.0, 68.0)
    assert sc.constant_grid.added_weight_lb == (0.0, 35.0)
    # 35 lb adds 35/g: the variable machine's printed M3 with 35 lb is 0.363
    assert lumped(sc.variable.plant(68.0, 35.0)).m3 == pytest.approx(0.363, abs=5e-4)
    for key in ("measured", "damping", "theory_constant", "theory_variable"):
        assert sc.data[key].is_file()


def _write(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    text = DEFAULT.read_text(encoding="utf-8")
    assert old in text, old
    p = tmp_path / "user.toml"
    p.write_text(text.replace(old, new, count), encoding="utf-8")
    return p


CASES = [
    # (old text, new text, key named in the message, words in the message)
    ("housing_mass_lb_s2_in = 0.268    # M1, crankshaft", "# removed",
     "constant.housing_mass_lb_s2_in", "missing"),
    ("crank_throw_in = 2.0             # R", "crank_throw_in = 2.0\ncrank_thow_in = 2.0  #",
     "constant.crank_thow_in", "unknown key"),
    ("slide_mass_lb_s2_in = 0.228", "slide_mass_lb_s2_in = 0.0", "variable.slide_mass_lb_s2_in",
     "positive"),
    ("rod_mass_lb_s2_in = 0.272", "rod_mass_lb_s2_in = -0.272", "variable.rod_mass_lb_s2_in",
     "positive"),
    ("spring_lb_in = [38, 52, 68]", "spring_lb_in = [38, 0, 68]", "constant.spring_lb_in",
     "positive"),
    ("spring_lb_in = [68]", "spring_lb_in = [-68]", "variable.spring_lb_in", "positive"),
    ("crank_throw_in = 2.0             # R", 'crank_throw_in = "two"  #',
     "constant.crank_throw_in", "number"),
    ("added_weight_lb = [0, 35]        # steel", "added_weight_lb = 35  #",
     "constant.added_weight_lb", "list"),
    ("closed_deg = 69.2752", "closed_deg = true", "variable.valve.closed_deg", "number"),
    ('name = "Kramer (1967) laboratory tests"', "name = 3", "name", "string"),
]


@pytest.mark.parametrize("old,new,key,words", CASES)
def test_invalid_scenario_names_file_and_key(tmp_path: Path, old: str, new: str, key: str,
                                             words: str) -> None:
    p = _write(tmp_path, old, new)
    with pytest.raises(InputError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert str(p) in msg
    assert f"'{key}'" in msg
    assert words in msg
    assert exc.value.key == key


def test_missing_section_and_file(tmp_path: Path) -> None:
    text = DEFAULT.read_text(encoding="utf-8")
    p = tmp_path / "nomeas.toml"
    p.write_text(text.split("[measurement]")[0], encoding="utf-8")
    with pytest.raises(InputError, match="measurement"):
        load_scenario(p)
    with pytest.raises(InputError, match="not found"):
        load_scenario(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed\n", encoding="utf-8")
    with pytest.raises(InputError, match="TOML"):
        load_scenario(bad)


@pytest.mark.parametrize("command", [["sweep"], ["compare"]])
@pytest.mark.parametrize("old,new,key,words", CASES[:5])
def test_cli_bad_scenario_exits_2(tmp_path: Path, command: list[str], old: str, new: str,
                                  key: str, words: str) -> None:
    p = _write(tmp_path, old, new)
    res = CliRunner().invoke(app, [*command, "--scenario", str(p), "--json"])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    assert res.stdout == ""
    err = re.sub(r"\s+", " ", res.stderr)
    assert err.startswith("shakerctl: error:")
    assert key in err and "user.toml" in err
