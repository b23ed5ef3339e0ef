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
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.fresh import ROOT, ThesisDiagnosis, run_cli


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


#: the file that tells the test processes the kernels are compiled (set for them here)
KERNELS_READY = "SHAKERCTL_TEST_KERNELS_READY"


def pytest_configure(config: pytest.Config) -> None:
    """Compile the numba kernels once, in a process of their own started before the test
    processes: on a fresh clone numba's cache is empty, and every process that reached a
    kernel before the cache was written would compile it again (about 20 s each).  The test
    processes collect meanwhile and wait for it before their first test."""
    if os.environ.get("PYTEST_XDIST_WORKER") or config.option.collectonly:
        return
    if config.option.help or config.option.version:
        return
    marker = Path(tempfile.mkdtemp(prefix="shakerctl-kernels-")) / "compiled"
    os.environ[KERNELS_READY] = str(marker)
    config.stash[_KERNELS] = subprocess.Popen([sys.executable, "-m", "tests.kernels",
                                               str(marker)], cwd=ROOT)


_KERNELS = pytest.StashKey[subprocess.Popen]()  # type: ignore[type-arg]


def pytest_collection_finish() -> None:
    """A test process waits for the kernels (at most 10 minutes: then it compiles its own)."""
    marker = os.environ.get(KERNELS_READY)
    if not marker:
        return
    deadline = time.monotonic() + 600.0
    while not Path(marker).exists() and time.monotonic() < deadline:
        time.sleep(0.1)


def pytest_unconfigure(config: pytest.Config) -> None:
    proc = config.stash.get(_KERNELS, None)
    if proc is not None:
        proc.wait()
        shutil.rmtree(Path(os.environ.pop(KERNELS_READY)).parent, ignore_errors=True)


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
