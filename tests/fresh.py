"""Commands in fresh processes: no table, cache or compiled kernel of another test reused."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

#: set by ``tests/conftest.py`` in a test process that runs beside others: the value of
#: ``SHAKERCTL_WORKERS`` outside the tests ("" for none)
OUTSIDE_WORKERS = "SHAKERCTL_TEST_OUTSIDE_WORKERS"


def default_env() -> dict[str, str]:
    """The environment a user's command runs in: this one, with ``SHAKERCTL_WORKERS`` as it
    was outside the tests (the test processes of a parallel run diagnose in one process
    each, ``tests/conftest.py``; a command started here takes its default workers)."""
    env = dict(os.environ)
    if OUTSIDE_WORKERS in env:
        outside = env.pop(OUTSIDE_WORKERS)
        env.pop("SHAKERCTL_WORKERS", None)
        if outside:
            env["SHAKERCTL_WORKERS"] = outside
    return env


def run_cli(args: list[str], timeout_s: float = 1800.0, **kw: Any
            ) -> subprocess.CompletedProcess[str]:
    """The real command in a fresh process (no caches warmed by other tests)."""
    return subprocess.run([sys.executable, "-c", "from shakerctl.cli.app import main; main()",
                           *args], capture_output=True, text=True, timeout=timeout_s,
                          cwd=ROOT, check=False, **{"env": default_env(), **kw})


@dataclass(frozen=True)
class ThesisDiagnosis:
    """One fresh-process run of ``shakerctl diagnose --save FIT --json`` on the default."""

    stdout: str  # the JSON document, as printed
    stderr: str
    fit_toml: Path  # the scenario with the fitted model

    @property
    def json(self) -> Any:
        return json.loads(self.stdout)
