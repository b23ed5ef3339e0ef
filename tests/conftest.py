"""Shared test machinery: figures printed after the run, and the thesis's study computed once.

Figures (a tally, a measured scatter) are attached to a test's report as a user property
``figures`` with :func:`figures`; the controlling process prints them after the run, in the
order of the tests, also when the tests run in ``pytest-xdist`` workers (a worker's own
output is not shown).

The fixture :func:`thesis_diagnosis` runs the thesis's diagnosis once per test
run, in a fresh process of its own (``shakerctl diagnose --save FILE --json``, no table
of another test reused): every test that reads the default diagnosis's JSON or its saved fit
shares that run.

With ``pytest-xdist`` (``-n auto --dist loadgroup``, the default options) the tests that use
a module-scoped fixture of their module are put in one group (``xdist_group``: the module's
name), so that the fixture (a report, a control design, a sweep) is built once.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.fresh import ThesisDiagnosis, run_cli


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive lock on ``path`` among the processes of this run (POSIX ``flock``; where
    there is none, each process computes its own)."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def thesis_diagnosis(tmp_path_factory: pytest.TempPathFactory) -> ThesisDiagnosis:
    """The default diagnosis, its fit saved into a folder that ``--save`` makes: run once
    for the whole run, the ``pytest-xdist`` workers of one run sharing it (in the folder all
    their temporary folders are in, under a lock)."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    folder = base / "thesis-diagnosis"
    fit = folder / "sub" / "fitted.toml"
    with _locked(base / "thesis-diagnosis.lock"):
        if not (folder / "stdout.json").is_file():
            folder.mkdir(exist_ok=True)
            proc = run_cli(["diagnose", "--save", str(fit), "--json"])
            assert proc.returncode == 0, proc.stderr[-3000:]
            (folder / "stderr.txt").write_text(proc.stderr, encoding="utf-8")
            (folder / "stdout.json").write_text(proc.stdout, encoding="utf-8")
    assert fit.is_file()
    return ThesisDiagnosis((folder / "stdout.json").read_text(encoding="utf-8"),
                           (folder / "stderr.txt").read_text(encoding="utf-8"), fit)


def pytest_configure(config: pytest.Config) -> None:
    """Compile the numba kernels once, before the test processes start: on a fresh clone
    numba's cache is empty, and every process that reached a kernel before the cache was
    written would compile it again (about 20 s each)."""
    if os.environ.get("PYTEST_XDIST_WORKER") or config.option.collectonly:
        return
    if config.option.help or config.option.version:
        return
    warm_kernels()


def warm_kernels() -> None:
    """Every compiled kernel, each signature the solvers use: a steady state with a clearance
    of each machine and one with seal friction, and the surrogate's basis."""
    import numpy as np

    from shakerctl.analyses.diagnose import surrogate
    from shakerctl.effects import Clearance, CoulombFriction
    from shakerctl.model.scenario import load_scenario
    from shakerctl.solvers import dynamics, march_jit
    from shakerctl.solvers.steady import steady_states

    march_jit.warm()
    dynamics.warm()
    surrogate.warm()
    sc = load_scenario()
    steady_states(sc.constant.plant(52.0, 0.0), np.array([408.0]), None,
                  Clearance(0.02, 5e4), sc.measurement)
    steady_states(sc.variable.plant(68.0, 0.0), np.array([408.0, 500.0]), 2.0,
                  Clearance(0.02, 5e4), sc.measurement)
    steady_states(sc.variable.plant(68.0, 0.0), np.array([408.0]), 2.0,
                  CoulombFriction(40.0), sc.measurement)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """A test that uses a module-scoped fixture of its module joins the module's group."""
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        module = getattr(item, "module", None)
        if info is None or module is None:
            continue
        for defs in info.name2fixturedefs.values():
            if any(d.scope == "module" for d in defs):
                item.add_marker(pytest.mark.xdist_group(module.__name__))
                break


@pytest.fixture
def figures(record_property: Any) -> Any:
    """``figures(*lines)``: lines printed after the run under this test's name."""

    def add(*lines: str) -> None:
        record_property("figures", "\n".join(lines))

    return add


_FIGURES: list[tuple[str, str]] = []
_HIDDEN: list[tuple[str, dict[str, Any]]] = []


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.when != "call":
        return
    for name, value in report.user_properties:
        if name == "figures":
            _FIGURES.append((report.nodeid, str(value)))
        elif name == "hidden_effect":  # tests/test_diagnose.py::test_hidden_effect_is_found
            _HIDDEN.append((report.nodeid, json.loads(str(value))))


def hidden_effect_tally(cases: list[dict[str, Any]]) -> list[str]:
    """The hidden-effect success rate and one line a case (``ok``, ``FAIL``: the data show
    the effect and the diagnosis missed it, ``n/d``: the data cannot show it)."""
    ok = sum(bool(c["ok"]) for c in cases)
    det = [c for c in cases if c["detectable"]]
    ok_det = sum(bool(c["ok"]) for c in det)
    return [f"hidden-effect success rate: {ok}/{len(cases)} = {ok / len(cases):.0%} of all "
            f"cases; {ok_det}/{len(det)} of the cases whose effect the data can show",
            *(f"  {c['line']}" for c in cases)]


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if _HIDDEN:
        terminalreporter.section("hidden-effect tally")
        for line in hidden_effect_tally([c for _, c in sorted(_HIDDEN, key=lambda x: x[0])]):
            terminalreporter.write_line(line)
    if _FIGURES:
        terminalreporter.section("measured figures")
        for nodeid, text in sorted(_FIGURES):
            terminalreporter.write_line(nodeid)
            for line in text.splitlines():
                terminalreporter.write_line("  " + line)
