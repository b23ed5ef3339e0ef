"""Commands in fresh processes: no table, cache or compiled kernel of another test reused."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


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
