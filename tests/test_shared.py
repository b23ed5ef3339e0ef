"""The memo of the shared analyses (``tests/shared.py``): once per input, copies handed out."""

from __future__ import annotations

import threading

import numpy as np

from tests import shared
from tests.fresh import ROOT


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


def test_calls_in_the_forms_the_analysis_works_on_share_one_key() -> None:
    """A measured file by its path and by its readings, a machine left out and the valved
    machine the analysis picks: one key each; another machine or another file: another key."""
    from shakerctl.analyses.control import stroke_control
    from shakerctl.analyses.diagnose import diagnose
    from shakerctl.analyses.measured import load_measured
    from shakerctl.model.scenario import load_scenario

    sc = load_scenario(None)
    path = sc.data["measured"]
    name = "shakerctl.analyses.diagnose.run.diagnose"
    by_path = shared.call_key(name, diagnose, (path, sc), {})
    assert by_path is not None
    assert shared.call_key(name, diagnose, (load_measured(path), sc), {"executor": None}) \
        == by_path
    assert shared.call_key(name, diagnose, (path, sc), {"cv": False}) != by_path
    name = "shakerctl.analyses.control.core.stroke_control"
    ramp = (0.3, 1.4, 8.0)
    left_out = shared.call_key(name, stroke_control, (ramp,), {"scenario": sc})
    assert shared.call_key(name, stroke_control, (ramp,),
                           {"scenario": sc, "machine": "variable"}) == left_out
    hitch = load_scenario(ROOT / "scenarios/examples/hitch_mount.toml")
    assert shared.call_key(name, stroke_control, (ramp,), {"scenario": hitch}) != left_out
    # a machine the scenario does not have: not shared (the analysis refuses it itself)
    assert shared.call_key(name, stroke_control, (ramp,),
                           {"scenario": sc, "machine": "nope"}) is None
