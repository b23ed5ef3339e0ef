"""Shared test machinery: figures printed after the run, and the thesis's study computed once.

Figures (a tally, a measured scatter) are attached to a test's report as a user property
``figures`` with :func:`figures`; the controlling process prints them after the run, in the
order of the tests, also when the tests run in ``pytest-xdist`` workers (a worker's own
output is not shown).

The fixture :func:`thesis_diagnosis` reads the thesis's diagnosis run once per test run in
a fresh process of its own (``shakerctl diagnose --save FILE --json``, no table of another
test reused; started at the start of the run, :data:`BACKGROUND`): every test that reads
the default diagnosis's JSON or its saved fit shares that run (started when the first test
process has collected a test that reads it).  ``mypy shakerctl`` runs the same way
(:func:`mypy_run`) while the kernels compile.

The test processes take every CPU (``-n auto``), so the analyses inside them run in their own
process: ``SHAKERCTL_WORKERS=1`` and one BLAS thread (:data:`tests.fresh.SERIAL_ENV`, where
the user has not set them), which saves the forks, the tables sent back and the threads of a
nested pool; the tests of the worker processes ask for them (``LocalProcesses(2)``, or a
command run in :func:`tests.fresh.user_env`, as the thesis's shared diagnosis is).  With
``-n 0`` (one test process) the analyses keep the user's defaults.

With ``pytest-xdist`` (``-n auto --dist loadgroup``, the default options) the tests that use
a module-scoped fixture of their module are put in one group (``xdist_group``: the module's
name), so that the fixture (a report, a control design, a sweep) is built once.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tests.fresh import ROOT, ThesisDiagnosis, kernels_ready, serial_env_apply, user_env


@dataclass(frozen=True)
class Background:
    """A command the run starts in a process of its own (:mod:`tests.background`) once a
    collected test reads its fixture, so that it runs beside the first tests instead of inside
    one; the fixture waits for it."""

    fixture: str
    argv: tuple[str, ...]
    #: after the numba kernels are compiled (it runs them)
    kernels: bool
    #: in the user's environment (the default worker processes and BLAS threads)
    as_user: bool


_CLI = (sys.executable, "-c", "from shakerctl.cli.app import main; main()")
#: the run's background commands, by the variable that names their folder
BACKGROUND = {
    # the thesis's diagnosis, shared by every test that reads it or its saved fit
    "SHAKERCTL_TEST_THESIS_RUN": Background(
        "thesis_diagnosis", (*_CLI, "diagnose", "--save", "{folder}/sub/fitted.toml", "--json"),
        kernels=True, as_user=True),
    # mypy on the package (about 20 s of one core, while the kernels compile on the other)
    "SHAKERCTL_TEST_MYPY_RUN": Background(
        "mypy_run", (sys.executable, "-m", "mypy", "shakerctl"), kernels=False, as_user=False),
}


def _background_result(var: str) -> subprocess.CompletedProcess[str]:
    """The finished background command of ``var`` (waited for, at most 30 minutes)."""
    folder = Path(os.environ[var])
    status = folder / "status.txt"
    deadline = time.monotonic() + 1800.0
    while not status.is_file() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert status.is_file(), f"{BACKGROUND[var].fixture} did not finish within 30 minutes"
    return subprocess.CompletedProcess(
        list(BACKGROUND[var].argv), int(status.read_text(encoding="utf-8")),
        (folder / "stdout.txt").read_text(encoding="utf-8"),
        (folder / "stderr.txt").read_text(encoding="utf-8"))


@pytest.fixture(scope="session")
def thesis_diagnosis() -> ThesisDiagnosis:
    """The default diagnosis, its fit saved into a folder that ``--save`` makes: run once for
    the whole run in a fresh process (:data:`BACKGROUND`, started with the run beside the
    test processes, which share it), waited for here."""
    var = "SHAKERCTL_TEST_THESIS_RUN"
    res = _background_result(var)
    assert res.returncode == 0, res.stderr[-3000:]
    fit = Path(os.environ[var]) / "sub" / "fitted.toml"
    assert fit.is_file()
    return ThesisDiagnosis(res.stdout, res.stderr, fit)


@pytest.fixture(scope="session")
def mypy_run() -> subprocess.CompletedProcess[str]:
    """``mypy shakerctl``, run once beside the first tests (:data:`BACKGROUND`)."""
    return _background_result("SHAKERCTL_TEST_MYPY_RUN")


#: the file that tells the test processes the kernels are compiled (set for them here)
KERNELS_READY = "SHAKERCTL_TEST_KERNELS_READY"


def pytest_configure(config: pytest.Config) -> None:
    """Compile the numba kernels once, in two processes of their own (:data:`tests.kernels.
    PARTS`) started before the test processes: on a fresh clone numba's cache is empty, and
    every process that reached a kernel before the cache was written would compile it again
    (about 20 s each).  The test processes collect meanwhile and wait for both before their
    first test.  Every process
    registers the starter of the background commands (:class:`_BackgroundStarter`); the serial
    settings are made here, before the test processes start (they inherit them)."""
    config.pluginmanager.register(_BackgroundStarter(), "shakerctl-background-starter")
    if config.getoption("numprocesses", None) not in (None, 0, "0"):
        serial_env_apply()  # test processes on every CPU (in one process, the user's defaults)
    if os.environ.get("PYTEST_XDIST_WORKER") or config.option.collectonly:
        return
    if config.option.help or config.option.version:
        return
    from tests.kernels import PARTS

    folder = Path(tempfile.mkdtemp(prefix="shakerctl-kernels-"))
    os.environ[KERNELS_READY] = os.pathsep.join(str(folder / part) for part in PARTS)
    config.stash[_KERNELS] = [subprocess.Popen([sys.executable, "-m", "tests.kernels", part,
                                                str(folder / part)], cwd=ROOT)
                              for part in PARTS]
    for var in BACKGROUND:
        os.environ[var] = tempfile.mkdtemp(prefix="shakerctl-background-")


_KERNELS = pytest.StashKey[list]()  # type: ignore[type-arg]
_STARTED = pytest.StashKey[list]()  # type: ignore[type-arg]


def pytest_collection_finish() -> None:
    """A test process waits for the kernels (at most 10 minutes: then it compiles its own)."""
    kernels_ready(os.environ.get(KERNELS_READY, ""), 600.0)


def pytest_unconfigure(config: pytest.Config) -> None:
    procs = config.stash.get(_KERNELS, None)
    if procs is not None:
        for proc in procs:
            proc.wait()
        markers = os.environ.pop(KERNELS_READY).split(os.pathsep)
        shutil.rmtree(Path(markers[0]).parent, ignore_errors=True)
    for proc in config.stash.get(_STARTED, []):
        proc.wait()
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        for var in BACKGROUND:
            if var in os.environ:
                shutil.rmtree(os.environ.pop(var), ignore_errors=True)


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


class _BackgroundStarter:
    """Starts each of the run's background commands (:data:`BACKGROUND`) when a collected test
    reads its fixture, after the deselection (``-m``, ``-k``): in the first process to collect
    (the folder's ``started`` made atomically), so that it runs while the first tests do."""

    @pytest.hookimpl(trylast=True)
    def pytest_collection_modifyitems(self, config: pytest.Config,
                                      items: list[pytest.Item]) -> None:
        for var, bg in BACKGROUND.items():
            folder = os.environ.get(var)
            if not folder or not any(bg.fixture in getattr(it, "fixturenames", ())
                                     for it in items):
                continue
            try:
                (Path(folder) / "started").mkdir()
            except FileExistsError:
                continue
            kernels = os.environ.get(KERNELS_READY, "") if bg.kernels else ""
            config.stash.setdefault(_STARTED, []).append(subprocess.Popen(
                [sys.executable, "-m", "tests.background", folder, kernels, *bg.argv],
                cwd=ROOT, env=user_env() if bg.as_user else None))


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
