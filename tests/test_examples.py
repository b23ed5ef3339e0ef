"""Machines that are not in the thesis: the example networks of ``scenarios/examples/``.

Each example loads, sweeps through the command line, and reduces to a thesis machine in a
limit: the hitch example with a vanishing hitch is the thesis's variable machine; the
cylinder-between-housing-and-slide layout with the valve closed is a constant-stroke machine
whose reaction mass is housing + slide.  Bad networks in a scenario file give one message
naming the file and the key, exit 2.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from shakerctl.cli.app import app
from shakerctl.errors import InputError
from shakerctl.model.machine import NetworkMachine
from shakerctl.model.network import Dashpot, Spring
from shakerctl.model.scenario import default_scenario_path, load_scenario
from tests.closed_forms import frf_constant

EXAMPLES = default_scenario_path().parent / "examples"
HITCH = EXAMPLES / "hitch_mount.toml"
CYLINDER = EXAMPLES / "cylinder_at_housing.toml"
TRUNK = EXAMPLES / "trunk_shaker.toml"
OMEGA = np.linspace(20.0, 70.0, 26)


@pytest.mark.parametrize("path", [HITCH, CYLINDER], ids=["hitch", "cylinder_at_housing"])
def test_example_sweeps_from_the_command_line(path: Path) -> None:
    sc = load_scenario(path)
    (name,) = sc.machine_names
    res = CliRunner().invoke(app, ["sweep", "--scenario", str(path), "--freq", "325,408",
                                   "--valve", "0,60,90", "--json"])
    assert res.exit_code == 0, res.output
    recs = json.loads(res.stdout)
    assert len(recs) == 2 * 3 * len(sc.grid(name).added_weight_lb)
    assert all(r["machine"] == name and r["stroke_pp_in"] > 0 for r in recs)
    # the valve sets the stroke: more closed, more stroke, at every configuration
    by = {(r["freq_cpm"], r["added_weight_lb"], r["valve_deg"]): r["stroke_pp_in"]
          for r in recs}
    for f in (325.0, 408.0):
        for w in sc.grid(name).added_weight_lb:
            assert by[(f, w, 0.0)] < by[(f, w, 60.0)] < by[(f, w, 90.0)]


def test_hitch_without_stiffness_is_the_thesis_machine() -> None:
    """A hitch of vanishing stiffness and damping: the thesis's variable machine."""
    m = load_scenario(HITCH).machine("hitch")
    assert isinstance(m, NetworkMachine)
    loose = dataclasses.replace(m, network=dataclasses.replace(m.network, elements=tuple(
        dataclasses.replace(e, stiffness_lb_in=0.0) if isinstance(e, Spring) and e.name ==
        "hitch" else dataclasses.replace(e, damping_lb_s_in=0.0) if isinstance(e, Dashpot)
        else e for e in m.network.elements)))
    thesis = load_scenario().variable.with_beam_damping_ratio(0.02)
    c = np.geomspace(0.5, 100.0, 7)[:, None]
    for w in (0.0, 35.0):
        np.testing.assert_allclose(loose.response(68.0, w)(OMEGA, c),
                                   thesis.response(68.0, w)(OMEGA, c), rtol=1e-9)
    # the hitch takes stroke away from the beam at the thesis's crank speeds (325-535 cpm)
    w = np.linspace(34.0, 56.0, 12)
    assert np.all(np.abs(m.response(68.0)(w, 3.0)) < np.abs(thesis.response(68.0)(w, 3.0)))


def test_cylinder_at_housing_closed_is_a_constant_machine() -> None:
    """Valve closed: housing and slide are one reaction mass M1 + M2 on the crank."""
    m = load_scenario(CYLINDER).machine("cylinder_at_housing")
    bodies = {b.name: b.mass_lb_s2_in for b in m.network.bodies}
    total = sum(bodies.values())
    cb = 2 * 0.02 * np.sqrt(68.0 * total)
    ref = frf_constant(OMEGA, bodies["housing"] + bodies["slide"], bodies["boom"], 68.0, cb)
    np.testing.assert_allclose(m.response(68.0)(OMEGA, 1e9), ref, rtol=1e-6)
    # valve open: the slide alone reacts
    cb_open = 2 * 0.02 * np.sqrt(68.0 * total)
    ref_open = frf_constant(OMEGA, bodies["slide"], bodies["boom"], 68.0, cb_open)
    np.testing.assert_allclose(m.response(68.0)(OMEGA, 1e-9), ref_open, rtol=1e-6)


@pytest.mark.parametrize(("old", "new", "key"), [
    ('a = "slide"\nb = "rod"', 'a = "slide"\nb = "truck"', "machines.hitch.elements[1].b"),
    ('a = "slide"\nb = "rod"', 'a = "slide"\nb = "slide"', "machines.hitch.elements[1].b"),
    ('type = "crank"', 'type = "dashpot"\ndamping_lb_s_in = 1.0', "machines.hitch.elements"),
    ("mass_lb_s2_in = 0.268", "mass_lb_s2_in = 0.0", "machines.hitch.bodies[0].mass_lb_s2_in"),
    ('beam = "rod"', 'beam = "beam"', "machines.hitch.beam"),
    ('type = "crank"', 'type = "gear"', "machines.hitch.elements[0].type"),
])
def test_bad_networks_name_file_and_key(tmp_path: Path, old: str, new: str, key: str) -> None:
    text = HITCH.read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        load_scenario(bad)
    assert str(bad) in str(exc.value) and key in str(exc.value)
    res = CliRunner().invoke(app, ["sweep", "--scenario", str(bad)])
    assert res.exit_code == 2 and "Traceback" not in res.output and key in res.output


def test_disconnected_body_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(HITCH.read_text() + '\n[[machines.hitch.bodies]]\nname = "loose"\n'
                   "mass_lb_s2_in = 0.1\n")
    with pytest.raises(InputError, match=r"not connected to ground.*|bodies\[3\]"):
        load_scenario(bad)


def test_trunk_shaker_is_the_constant_machine_s_closed_form() -> None:
    """The trunk shaker (no valve, other masses, a 1.5 in throw) is a constant-stroke machine:
    its response is the closed form of Kramer (1967) Eq. 3 with its own masses, and far above
    the limb's resonance the stroke tends to ``2 R M1 / (M1 + M2)``."""
    sc = load_scenario(TRUNK)
    m = sc.machine("trunk")
    assert not m.has_valve and m.network.crank_throw_in == 1.5
    bodies = {b.name: b.mass_lb_s2_in for b in m.network.bodies}
    for k in sc.grid("trunk").spring_lb_in:
        cb = 2 * 0.03 * np.sqrt(k * sum(bodies.values()))
        ref = frf_constant(OMEGA, bodies["housing"], bodies["boom"], k, cb)
        np.testing.assert_allclose(m.response(float(k))(OMEGA, 0.0), ref, rtol=1e-6)
    far = np.abs(m.response(70.0)(np.array([1e4]), 0.0))[0] * 2 * 1.5
    assert far == pytest.approx(2 * 1.5 * 0.40 / 1.00, rel=1e-6)


# --- the worked examples' measured files -----------------------------------------------------

def _example_ids() -> list[str]:
    from tests import diagnose_generator as gen

    return [ex.machine for ex in gen.EXAMPLES]


def _example(machine: str):  # type: ignore[no-untyped-def]
    from tests import diagnose_generator as gen

    return next(ex for ex in gen.EXAMPLES if ex.machine == machine)


def _example_rows(machine: str) -> list[dict[str, str]]:
    import csv

    with _example(machine).data.open(encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("machine", _example_ids())
def test_example_file_is_the_generators(machine: str) -> None:
    """A worked example's measured file is, byte for byte, what the generator makes of its
    hidden cause: the brute-force readings at every point of the machine's test grid (a
    reference stored per content, ``tests/references.py``), then the measurement model; every
    row names the cause, and the example's scenario reads the file (its ``[data]``)."""
    from tests import diagnose_generator as gen
    from tests.references import stored

    ex = _example(machine)
    truth = stored(f"example-{machine}",
                   {"function": "Example.readings",
                    "example": (ex.machine, ex.effect, ex.params, ex.seed),
                    "scenario": ex.scenario.read_text(encoding="utf-8")},
                   lambda: dict(zip(("stroke_pp_in", "accel_0p_in_s2"), ex.readings(),
                                    strict=True)))
    text = ex.csv(truth["stroke_pp_in"], truth["accel_0p_in_s2"])
    assert ex.data.read_text(encoding="utf-8") == text
    rows = _example_rows(machine)
    sc = load_scenario(ex.scenario)
    assert sc.data["measured"] == ex.data.resolve()
    g = sc.grid(machine)
    n_valves = len(g.valve_deg) if sc.machine(machine).has_valve else 1
    assert len(rows) == len(gen.network_points(sc, machine)) == (
        len(g.spring_lb_in) * len(g.added_weight_lb) * len(g.freq_cpm) * n_valves)
    assert all(r["machine"] == machine and f"hidden {ex.effect}" in r["source"] for r in rows)


@pytest.mark.slow
@pytest.mark.parametrize("machine", _example_ids())
def test_diagnose_names_the_example_s_hidden_cause(machine: str) -> None:
    """``diagnose --scenario EXAMPLE.toml`` reads the example's measured file (its ``[data]``),
    names the hidden cause and recovers its parameters: the hitch mount and the cylinder at
    the housing (another topology) within 30 % (measured 36.25 for 40 lb/in, 23.8 for 25),
    and a constant-stroke trunk shaker of other masses (0.40 / 0.60 lb-s^2/in) and another
    crank throw (1.5 in) whose crank is worn to 94 % of its throw, within 1 % (measured
    0.9401 +/- 0.0014)."""
    ex = _example(machine)
    res = CliRunner().invoke(app, ["diagnose", "--scenario", str(ex.scenario), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)[machine]
    assert doc["best_effect"] == ex.effect
    fitted = next(c for c in doc["candidates"] if c["effect"] == ex.effect)["params"]
    for k, v in ex.params.items():
        assert fitted[k] == pytest.approx(v, rel=ex.param_rel_tol), (k, fitted[k])


def test_a_measured_file_names_the_scenario_s_machines(tmp_path: Path) -> None:
    """The ``machine`` column names any machine of the scenario; another name is refused with
    the scenario's machines in the message, and without a scenario the thesis's two."""
    from shakerctl.analyses.measured import load_measured, machine_valves, parse_measured

    sc = load_scenario(HITCH)
    md = load_measured(sc.data["measured"], machines=machine_valves(sc))
    assert list(md.machines) == ["hitch"] and len(md["hitch"]) == 80
    head = "machine,freq_cpm,spring_lb_in,added_weight_lb,valve_deg,stroke_pp_in,accel_0p_in_s2"
    with pytest.raises(InputError, match=r"line 2: column 'machine': unknown machine 'hitch' "
                                         r"\(the scenario's machines: 'constant' or 'variable'\)"):
        parse_measured(f"{head}\nhitch,325,68,0,0,0.2,300\n", "x.csv")
    with pytest.raises(InputError, match="needs a valve angle"):
        parse_measured(f"{head}\nhitch,325,68,0,,0.2,300\n", "x.csv",
                       machines=machine_valves(sc))
