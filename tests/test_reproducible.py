"""The same answers on any machine: the diagnosis under perturbations that mimic another one.

Each diagnosis runs in a fresh process (no table built by another test is reused):

* ``reference``: as a user runs it (the default worker processes and BLAS threads);
* ``machine``: numpy without its AVX-512 code paths (``NPY_DISABLE_CPU_FEATURES=X86_V4``,
  where this CPU has them: other vector code computes ``sin``, ``exp`` and reductions with
  other rounding), OpenBLAS's kernels for an SSE3 CPU (``OPENBLAS_CORETYPE=Prescott`` on
  x86-64: other kernels, without fused multiply-add, in every solve and product), one BLAS
  thread and one worker process instead of two;
* ``data``: every reading scaled by ``1 + 1e-9`` (``1 - 1e-9`` for the variable machine's
  dataset) and the rows in reverse order (in the test processes' serial settings,
  ``tests.fresh.SERIAL_ENV``).

Asserted: the same named cause per machine (or, where either run reports its choice as not
robust, a common member of the tied sets), every candidate's score within its stated
tolerance (``score_tolerance``) and every fitted parameter within 1e-4 relative (linear and
periodic models) or :data:`tests.report_content.IMPACT_REL` (impact models).  The measured
scatter is printed.  Then: a diagnosis in a process that has diagnosed other data (its
tables kept) against a fresh process, bit for bit; and the compiled kernel against the numpy
reference steps on the readings of a clearance model at the thesis's test points.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from shakerctl.analyses.diagnose import Diagnosis, diagnose
from shakerctl.analyses.diagnose.fit import cached_keys
from shakerctl.analyses.measured import COLUMNS, load_measured, parse_measured
from shakerctl.model.scenario import default_scenario_path
from tests import diagnose_generator as gen
from tests.fresh import user_env
from tests.report_content import IMPACT_REL

ROOT = Path(__file__).resolve().parents[1]
MEASURED = default_scenario_path().parent / "data" / "kramer1967_measured.csv"
READINGS = ("stroke_pp_in", "accel_0p_in_s2")
PARAM_REL = 1e-4

_DIAGNOSE = """
import json, sys
sys.path.insert(0, {root!r})
from shakerctl.analyses.diagnose import diagnose
from shakerctl.analyses.measured import load_measured
from tests.test_reproducible import summary
scenario = None
if {case!r}:
    from tests import diagnose_generator as gen
    m, e, s = {case!r}
    scenario = gen.from_truth(m, e, int(s)).scenario
d = diagnose(load_measured({path!r}), scenario, effects={effects!r})
print(json.dumps(summary(d)))
"""


def _perturbed_csv(text: str, factor: float, path: Path) -> Path:
    """The readings scaled by ``factor``, the rows reversed."""
    lines = text.strip().splitlines()
    header = lines[0].split(",")
    cols = [header.index(c) for c in READINGS]
    rows = []
    for line in lines[1:]:
        cells = line.split(",")
        for c in cols:
            if cells[c].strip():
                cells[c] = repr(float(cells[c]) * factor)
        rows.append(",".join(cells))
    path.write_text("\n".join([lines[0], *reversed(rows)]) + "\n")
    return path


def summary(d: Diagnosis) -> Any:
    """Every machine's summary (the JSON of ``diagnose --json``) with its tied set."""
    out = {}
    for name, md in d.machines.items():
        out[name] = md.summary()
        out[name]["tied"] = list(md.decision.tied)
    return json.loads(json.dumps(out))


def _with_tied(doc: Any) -> Any:
    """``diagnose --json`` with each machine's tied set (:func:`summary`): the named cause
    first, then those the data cannot separate from it; none when nothing is named."""
    for md in doc.values():
        md["tied"] = ([] if md["best_effect"] == "none"
                      else [md["best_effect"], *md["not_separable"]])
    return doc


def _run(path: Path, case: tuple[str, str, int] | None, env: dict[str, str],
         effects: list[str] | None = None, as_user: bool = False) -> Any:
    """The diagnosis in a fresh process: in the test processes' serial settings, or
    ``as_user`` (the default worker processes and BLAS threads), with ``env`` on top."""
    code = _DIAGNOSE.format(root=str(ROOT), path=str(path), case=case, effects=effects)
    base = user_env() if as_user else dict(os.environ)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**base, **env}, cwd=ROOT, timeout=1800, check=False)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def _has_x86_v4() -> bool:
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return "avx512f" in flags


MACHINE_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "SHAKERCTL_WORKERS": "1",
               **({"NPY_DISABLE_CPU_FEATURES": "X86_V4"} if _has_x86_v4() else {}),
               **({"OPENBLAS_CORETYPE": "Prescott"}
                  if platform.machine().lower() in ("x86_64", "amd64") else {})}

DATASETS = [
    ("thesis", None, 1.0 + 1e-9),
    ("constant-clearance-1", ("constant", "clearance", 1), 1.0 + 1e-9),
    ("variable-fluid_compliance-0", ("variable", "fluid_compliance", 0), 1.0 - 1e-9),
]


def _compare(ref: Any, other: Any, label: str) -> list[str]:
    """Assert agreement within the stated tolerances; return the measured scatter lines."""
    lines = []
    assert set(ref) == set(other)
    for machine, r in ref.items():
        o = other[machine]
        if r["decision_robust"] and o["decision_robust"]:
            assert o["best_effect"] == r["best_effect"], f"{label} {machine}: named cause"
        else:
            assert set(r["tied"] or ["none"]) & set(o["tied"] or ["none"]), label
        ro = {c["effect"]: c for c in o["candidates"]}
        worst_lin, worst_imp, worst_par_lin, worst_par_imp = 0.0, 0.0, 0.0, 0.0
        for c in r["candidates"]:
            d = ro[c["effect"]]
            tol = max(c["score_tolerance"], d["score_tolerance"])
            ds = abs(d["score"] - c["score"])
            assert ds <= tol, f"{label} {machine} {c['effect']}: score {c['score']} vs {d['score']}"
            impact = tol >= 0.5
            for k, v in c["params"].items():
                rel = abs(d["params"][k] / v - 1.0) if v else abs(d["params"][k])
                assert rel <= (IMPACT_REL if impact else PARAM_REL), (
                    f"{label} {machine} {c['effect']} {k}: {v} vs {d['params'][k]}")
                if impact:
                    worst_par_imp = max(worst_par_imp, rel)
                else:
                    worst_par_lin = max(worst_par_lin, rel)
            if impact:
                worst_imp = max(worst_imp, ds)
            else:
                worst_lin = max(worst_lin, ds)
        lines.append(f"  {label:<8} {machine:<9} named {o['best_effect']:<28} (ref "
                     f"{r['best_effect']}); score scatter: linear/periodic {worst_lin:.1e}, "
                     f"impact {worst_imp:.1e}; parameters: {worst_par_lin:.1e} / "
                     f"{worst_par_imp:.1e} relative")
    return lines


@pytest.mark.slow
@pytest.mark.parametrize(("name", "case", "factor"), DATASETS, ids=[d[0] for d in DATASETS])
def test_same_answers_under_perturbations(name: str, case: tuple[str, str, int] | None,
                                          factor: float, tmp_path: Path,
                                          figures: Any, request: pytest.FixtureRequest) -> None:
    if case is None:
        text = MEASURED.read_text()
    else:
        text = gen.from_truth(*case).csv_text
    src = tmp_path / "data.csv"
    src.write_text(text)
    assert parse_measured(text, "x").machines  # the layout of COLUMNS
    assert set(COLUMNS) <= set(text.splitlines()[0].split(","))
    # the thesis's reference run is the fresh process of ``shakerctl diagnose --json`` that
    # every test reading that diagnosis shares (tests/conftest.py)
    ref = _run(src, case, {}, as_user=True) if case is not None else _with_tied(
        request.getfixturevalue("thesis_diagnosis").json)
    lines = [f"{name}:"]
    lines += _compare(ref, _run(src, case, MACHINE_ENV, as_user=True), "machine")
    lines += _compare(ref, _run(_perturbed_csv(text, factor, tmp_path / "p.csv"), case, {}),
                      "data")
    figures(*lines)


@pytest.mark.slow
def test_a_diagnosis_after_other_calls_is_the_fresh_process_one(tmp_path: Path) -> None:
    """A hidden clearance diagnosed in this process after another dataset on the same test
    grid (whose whole-range tables are kept and reused) and after a diagnosis of its own rows
    in reverse order: bit for bit the summary of a fresh process (every score, parameter,
    standard error and check), for a nonlinear candidate, a linear one and their
    combination."""
    effects = ["clearance", "sensor_gain", "clearance+sensor_gain"]
    case = ("constant", "clearance", 1)
    text = gen.from_truth(*case).csv_text
    src = tmp_path / "data.csv"
    src.write_text(text)
    fresh = _run(src, case, {}, effects)
    scenario = gen.from_truth(*case).scenario
    other = gen.from_truth("constant", "clearance", 0)
    diagnose(parse_measured(other.csv_text, "other"), other.scenario, effects=effects)
    diagnose(load_measured(_perturbed_csv(text, 1.0, tmp_path / "r.csv")), scenario,
             effects=effects)
    assert cached_keys()  # the tables of the diagnoses before, kept for this one
    again = summary(diagnose(load_measured(src), scenario, effects=effects))
    assert again == fresh


def test_compiled_kernel_equals_reference_steps(monkeypatch: pytest.MonkeyPatch) -> None:
    """The readings of a clearance model at the thesis's constant-machine test points: the
    compiled kernel against the numpy steps it replaces -- periodic points to 1e-7, chaotic
    ones (medians over cycles) within their reading scatter (the score within its tolerance)."""
    import dataclasses

    from shakerctl.analyses.diagnose.candidates import SCORE_TOL_IMPACT
    from shakerctl.analyses.diagnose.core import _chi2, score
    from shakerctl.analyses.diagnose.fit import make_problem
    from shakerctl.analyses.measured import load_measured
    from shakerctl.effects import Clearance
    from shakerctl.model.scenario import load_scenario
    from shakerctl.solvers import march_jit
    from shakerctl.solvers.steady import steady_states

    sc = load_scenario()
    prob = make_problem(load_measured(MEASURED)["constant"], sc.measurement)
    sel = np.flatnonzero(prob.spring == 52.0)
    mach = sc.constant.with_beam_damping_ratio(0.02)
    plants = [mach.plant(float(prob.spring[i]), float(prob.weight[i])) for i in sel]
    eff = Clearance(0.0237, 2.65e4)
    fast = steady_states(plants, prob.freq[sel], None, eff, sc.measurement)
    monkeypatch.setattr(march_jit, "supported", lambda model: False)
    ref = steady_states(plants, prob.freq[sel], None, eff, sc.measurement)
    per = np.asarray(fast.periodic) & np.asarray(ref.periodic)
    assert per.any()
    np.testing.assert_allclose(fast.stroke_pp_in[per], ref.stroke_pp_in[per], rtol=1e-7)
    np.testing.assert_allclose(fast.accel_0p_in_s2[per], ref.accel_0p_in_s2[per], rtol=1e-7)
    sub = dataclasses.replace(prob, stroke=prob.stroke[sel], accel=prob.accel[sel],
                              sig_a=prob.sig_a[sel])
    s_fast = score(*_chi2(sub, fast.stroke_pp_in, fast.accel_0p_in_s2), 2)
    s_ref = score(*_chi2(sub, ref.stroke_pp_in, ref.accel_0p_in_s2), 2)
    assert abs(s_fast - s_ref) <= SCORE_TOL_IMPACT
