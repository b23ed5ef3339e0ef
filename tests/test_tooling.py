"""The project's own checks run with the tests: ruff (E, W, F, I, B, UP) and mypy."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True,
                          text=True, check=False)


def test_ruff_clean() -> None:
    res = _run("ruff", "check", "shakerctl", "tests", "scripts")
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.slow
def test_mypy_clean(mypy_run: subprocess.CompletedProcess[str]) -> None:
    """``mypy shakerctl`` (run beside the first tests: ``tests/conftest.py``)."""
    assert mypy_run.returncode == 0, mypy_run.stdout + mypy_run.stderr


@pytest.mark.parametrize("bench", sorted((ROOT / "tests" / "benchmarks").glob("test_bench_*.py")),
                         ids=lambda p: p.name)
def test_benchmark_run_command(bench: Path) -> None:
    """Each benchmark's docstring gives the command that runs it from the repository root,
    with the active environment's ``python``."""
    import ast

    doc = " ".join((ast.get_docstring(ast.parse(bench.read_text(encoding="utf-8"))) or "").split())
    assert f"``python -m pytest tests/benchmarks/{bench.name} -s``" in doc
