"""Shared test machinery: figures printed after the run, and the thesis's study computed once.

Figures (a tally, a measured scatter) are attached to a test's report as a user property
``figures`` with :func:`figures`; the controlling process prints them after the run, in the
order of the tests, also when the tests run in ``pytest-xdist`` workers (a worker's own
output is not shown).

The fixture :func:`thesis_diagnosis` runs the thesis's diagnosis once per test
process, in a fresh process of its own (``shakerctl diagnose --save FILE --json``, no table
of another test reused): every test that reads the default diagnosis's JSON or its saved fit
shares that run.

With ``pytest-xdist`` (``-n auto --dist loadgroup``, the default options) the tests that use
a module-scoped fixture of their module are put in one group (``xdist_group``: the module's
name), so that the fixture (a report, a control design, a sweep) is built once.
"""

from __future__ import annotations

import json
from typing import Any

import pytest

from tests.fresh import ThesisDiagnosis, run_cli


@pytest.fixture(scope="session")
def thesis_diagnosis(tmp_path_factory: pytest.TempPathFactory) -> ThesisDiagnosis:
    """The default diagnosis, its fit saved into a folder that ``--save`` makes."""
    fit = tmp_path_factory.mktemp("thesis-fit") / "sub" / "fitted.toml"
    proc = run_cli(["diagnose", "--save", str(fit), "--json"])
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert fit.is_file()
    return ThesisDiagnosis(proc.stdout, proc.stderr, fit)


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
