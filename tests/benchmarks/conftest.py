"""The benchmarks time their work and print ratios: they run in this one process, without the
``pytest-xdist`` workers of the test suite's default options."""

from __future__ import annotations

from typing import Any

import pytest


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config: Any) -> None:
    if getattr(config.option, "numprocesses", None):
        config.option.numprocesses = 0
        config.option.dist = "no"
