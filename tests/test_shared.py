"""The memo of the shared analyses (``tests/shared.py``): once per input, copies handed out."""

from __future__ import annotations

import threading

import numpy as np

from tests import shared


def test_an_analysis_runs_once_per_distinct_input() -> None:
    calls = []

    def analysis(x: np.ndarray, scale: float = 1.0) -> dict[str, np.ndarray]:
        calls.append(1)
        return {"y": x * scale}

    f = shared.memoised("tests.analysis", analysis)
    a = f(np.arange(3.0), scale=2.0)
    b = f(np.arange(3.0), scale=2.0)  # an equal, separately made input
    assert len(calls) == 1
    assert a is not b and a["y"] is not b["y"]
    np.testing.assert_array_equal(a["y"], b["y"])
    a["y"][0] = 99.0  # a caller's change reaches no other caller
    assert f(np.arange(3.0), scale=2.0)["y"][0] == 0.0
    f(np.arange(3.0), 2.0)  # by position: the same call
    assert len(calls) == 1
    f(np.arange(3.0), scale=3.0)
    f(np.arange(4.0), scale=2.0)
    assert len(calls) == 3


def test_unpicklable_inputs_and_executors_run_as_they_are() -> None:
    calls = []

    def analysis(x: object, executor: object = None) -> int:
        calls.append(1)
        return 1

    f = shared.memoised("tests.analysis2", analysis)
    lock = threading.Lock()  # does not pickle
    f(lock), f(lock)
    f(1.0, executor="tcp://scheduler:8786"), f(1.0, executor="tcp://scheduler:8786")
    assert len(calls) == 4
