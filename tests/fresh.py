"""Commands in fresh processes: no table, cache or compiled kernel of another test reused."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

#: the test processes' own settings (``tests/conftest.py``): the test processes already take
#: every CPU (``-n auto``), so an analysis inside a test runs in its process (no pool of forked
#: workers, one BLAS thread) unless the test asks for workers; a variable the user set is kept
SERIAL_ENV = {"SHAKERCTL_WORKERS": "1", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
#: where ``tests/conftest.py`` records which of :data:`SERIAL_ENV` the user had not set
_ADDED = "SHAKERCTL_TEST_SERIAL_ADDED"


def serial_env_apply() -> None:
    """Set :data:`SERIAL_ENV` where the user has not (before the test processes start, which
    inherit it), and record which were added."""
    if _ADDED in os.environ:
        return
    added = [k for k in SERIAL_ENV if k not in os.environ]
    for k in added:
        os.environ[k] = SERIAL_ENV[k]
    os.environ[_ADDED] = ",".join(added)


def user_env() -> dict[str, str]:
    """The environment as the user has it: without the settings :func:`serial_env_apply`
    added (a command run with it uses the default worker processes and BLAS threads)."""
    added = set(filter(None, os.environ.get(_ADDED, "").split(",")))
    return {k: v for k, v in os.environ.items() if k not in added and k != _ADDED}


def kernels_ready(markers: str, timeout_s: float) -> None:
    """Wait until every marker file of ``markers`` (paths joined by ``os.pathsep``; none: no
    wait) exists, at most ``timeout_s``: the numba kernels are compiled (``tests/kernels.py``)."""
    deadline = time.monotonic() + timeout_s
    for marker in filter(None, markers.split(os.pathsep)):
        while not Path(marker).exists() and time.monotonic() < deadline:
            time.sleep(0.1)


def run_cli(args: list[str], timeout_s: float = 1800.0, **kw: Any
            ) -> subprocess.CompletedProcess[str]:
    """The real command in a fresh process (no caches warmed by other tests)."""
    return subprocess.run([sys.executable, "-c", "from shakerctl.cli.app import main; main()",
                           *args], capture_output=True, text=True, timeout=timeout_s,
                          cwd=ROOT, check=False, **kw)


@dataclass(frozen=True)
class ThesisDiagnosis:
    """One fresh-process run of ``shakerctl diagnose --save FIT --json`` on the default."""

    stdout: str  # the JSON document, as printed
    stderr: str
    fit_toml: Path  # the scenario with the fitted model

    @property
    def json(self) -> Any:
        return json.loads(self.stdout)
