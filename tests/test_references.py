"""The store of brute-force references (``tests/references.py``): complete keys, live values.

A stored reference replaces a live brute-force integration only if nothing it depends on can
change without changing its key, and if it is what the integration gives.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests import references

ROOT = Path(__file__).resolve().parents[1]

_IMPORTED = """
import sys
sys.path.insert(0, {root!r})
import numpy as np
from shakerctl.effects import Bracket, Clearance, FluidCompliance
from shakerctl.model.scenario import load_scenario
from shakerctl.solvers.steady import simulate_bruteforce
from tests import diagnose_generator as gen, references
sc = gen.test_scenario()
plant = sc.variable.plant(68.0, 0.0)
simulate_bruteforce(plant, 408.0, 2.0, Clearance(0.02, 5e4), sc.measurement, seconds=0.05,
                    cycles=1, samples_per_cycle=20)
gen.bruteforce_batch([sc.constant.plant(52.0, 0.0)], np.array([408.0]), None, Bracket(15.0),
                     sc.measurement, seconds=0.05, cycles=1, samples_per_cycle=20)
for effect, params in (("orifice_quadratic", {{}}), ("coulomb_friction", {{"friction_lb": 40.0}}),
                       ("fluid_compliance", {{"hydraulic_stiffness_lb_in": 2000.0}})):
    gen.simulate("variable", effect, params, sc, gen.grid_points("variable")[:1],
                 seconds=0.05, cycles=1, samples_per_cycle=20)
gen.simulate("constant", gen.OUTSIDE, {{"cubic_beam_lb_in3": 100.0}}, sc,
             gen.grid_points("constant")[:1], seconds=0.05, cycles=1, samples_per_cycle=20)
for name, m in sorted(sys.modules.items()):
    f = getattr(m, "__file__", None)
    if f and (name == "shakerctl" or name.startswith(("shakerctl.", "tests"))):
        print(f)
"""


@pytest.mark.slow
def test_the_key_holds_every_module_the_brute_force_runs_on() -> None:
    """In a fresh process the brute force of every kind of reference (a steady state, the
    generator's batch with the accelerometer's mount, a pair of effects on the valve, the
    cause outside the catalogue) loads only modules of :data:`references.DEPENDS`."""
    res = subprocess.run([sys.executable, "-c", _IMPORTED.format(root=str(ROOT))],
                         capture_output=True, text=True, cwd=ROOT, timeout=600, check=False)
    assert res.returncode == 0, res.stderr[-3000:]
    loaded = {Path(f).resolve() for f in res.stdout.split()}
    assert any(p.name == "bruteforce.py" for p in loaded)
    hashed = {p.resolve() for p in references.source_files()}
    assert loaded <= hashed, sorted(str(p.relative_to(ROOT)) for p in loaded - hashed)


def test_a_change_of_input_or_source_changes_the_key(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "pkg").mkdir()
    src = tmp_path / "pkg" / "law.py"
    src.write_text("K = 1.0\n")
    monkeypatch.setattr(references, "ROOT", tmp_path)
    monkeypatch.setattr(references, "DEPENDS", ("pkg",))
    first = references.key_of({"gap_in": 0.02})
    assert references.key_of({"gap_in": 0.02}) == first
    assert references.key_of({"gap_in": 0.021}) != first
    src.write_text("K = -1.0\n")  # a sign flipped in a force law
    assert references.key_of({"gap_in": 0.02}) != first


def test_a_stale_file_is_computed_again(tmp_path: Path) -> None:
    calls = []

    def compute() -> dict[str, object]:
        calls.append(1)
        return {"stroke_pp_in": [1.0, float("nan")], "periodic": True}

    a = references.stored("r", {"x": 1.0}, compute, tmp_path)
    b = references.stored("r", {"x": 1.0}, compute, tmp_path)
    assert len(calls) == 1 and a["periodic"] is True and b["stroke_pp_in"][0] == 1.0
    doc = json.loads((tmp_path / "r.json").read_text())
    doc["key"] = "0" * 64  # made by other code
    (tmp_path / "r.json").write_text(json.dumps(doc))
    references.stored("r", {"x": 1.0}, compute, tmp_path)
    assert len(calls) == 2
    references.stored("r", {"x": 2.0}, compute, tmp_path)  # other inputs
    assert len(calls) == 3
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary file left


@pytest.mark.slow
def test_a_stored_reference_is_the_live_integration() -> None:
    """The stored brute force of the seal-friction case is what a live integration gives,
    bit for bit (the store keeps every float exactly)."""
    from shakerctl.effects import CoulombFriction
    from shakerctl.model.scenario import load_scenario
    from shakerctl.solvers.steady import simulate_bruteforce

    sc = load_scenario()
    var = sc.variable.with_beam_damping_ratio(0.05)
    args = (var.plant(68.0, 0.0), 325.0, 1.0, CoulombFriction(40.0), sc.measurement)
    stored = references.bruteforce_steady_state("steady-coulomb-40", *args, cycles=4)
    live = simulate_bruteforce(*args, cycles=4)
    for name in references.READINGS:
        assert getattr(stored, name) == getattr(live, name), name
