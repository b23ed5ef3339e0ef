"""Pure analyses shared within one test process: a memo keyed on their inputs.

The README's examples repeat whole analyses with the same inputs (``diagnose`` and
``diagnose --save`` of the measured file, the report that diagnoses, plans and designs the
loop again).  Each analysis below is a function of its arguments only: the diagnosis after
other calls is bit for bit the fresh process's (``tests/test_reproducible.py``), the
solver's caches change no reading (``tests/test_steady_state.py``).  Inside ``with
sharing(monkeypatch):`` each of them runs once per distinct input in the process, keyed on
the pickled arguments (a scenario, measured data, options: their exact content); a call
whose arguments do not pickle, or that names an executor, runs as it is.  Every result is
handed out as a deep copy, so no caller sees another's changes.

Before the key is taken, an argument is put in the form the analysis itself turns it into
first (:data:`NORMAL_FORMS`): a measured file's path is its readings as ``diagnose`` loads them,
a machine left out is the valved machine the analysis picks (``valved_machine``).  So the
command line's ``diagnose`` and the report's, or ``control`` and the report's loop, share one
run.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import importlib
import inspect
import pickle
from collections.abc import Callable
from typing import Any

import pytest

#: (module, attribute): every binding of the shared analyses that a command or the report
#: calls through
BINDINGS = (
    ("shakerctl.analyses.diagnose", "diagnose"),
    ("shakerctl.report.fitted", "diagnose"),
    ("shakerctl.analyses.control", "stroke_control"),
    ("shakerctl.analyses.schedule", "schedule"),
    ("shakerctl.report.fitted", "schedule"),
    ("shakerctl.analyses.schedule.runup", "runup"),
    ("shakerctl.analyses.thesis.compare", "compare_thesis"),
    ("shakerctl.report.analyses", "compare_thesis"),
)



def _measured(args: dict[str, Any]) -> dict[str, Any]:
    from shakerctl.analyses.measured import MeasuredData, load_measured

    if not isinstance(args.get("data"), MeasuredData):
        args["data"] = load_measured(args["data"])  # as diagnose loads a path
    return args


def _valved(args: dict[str, Any]) -> dict[str, Any]:
    from shakerctl.analyses.schedule.realisation import valved_machine
    from shakerctl.model.scenario import Scenario

    if isinstance(args.get("scenario"), Scenario):
        args["machine"] = valved_machine(args["scenario"], args.get("machine"))
    return args


#: qualified name -> the argument forms the analysis works on (see the module's docstring)
NORMAL_FORMS: dict[str, Callable[[dict[str, Any]], dict[str, Any]]] = {
    "shakerctl.analyses.diagnose.run.diagnose": _measured,
    "shakerctl.analyses.control.core.stroke_control": _valved,
    "shakerctl.analyses.schedule.runup.runup": _valved,
    "shakerctl.analyses.schedule.core.schedule": _valved,
}

_MEMO: dict[tuple[str, str], Any] = {}
_CALLS: dict[str, list[str]] = {"computed": [], "shared": []}


def _key(args: tuple[Any, ...], kwargs: dict[str, Any]) -> str | None:
    if kwargs.get("executor") is not None:
        return None
    try:
        blob = pickle.dumps((args, sorted(kwargs.items())), protocol=5)
    except (pickle.PicklingError, TypeError, AttributeError):
        return None
    return hashlib.sha256(blob).hexdigest()


def call_key(name: str, func: Callable[..., Any], args: tuple[Any, ...],
             kwargs: dict[str, Any]) -> str | None:
    """The memo's key of a call of ``func`` (None: the call is not shared): one key for a
    call by position, by keyword or with the defaults spelt out, after :data:`NORMAL_FORMS`."""
    try:
        bound = inspect.signature(func).bind(*args, **kwargs)
    except TypeError:
        return None
    bound.apply_defaults()
    try:
        forms = NORMAL_FORMS.get(name, dict)(dict(bound.arguments))
    except Exception:  # noqa: BLE001 -- the analysis raises it itself, unshared
        return None
    return _key((), forms)


def memoised(name: str, func: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(func)
    def call(*args: Any, **kwargs: Any) -> Any:
        key = call_key(name, func, args, kwargs)
        if key is None:
            return func(*args, **kwargs)
        if (name, key) not in _MEMO:
            _MEMO[(name, key)] = func(*args, **kwargs)
            _CALLS["computed"].append(name)
        else:
            _CALLS["shared"].append(name)
        return copy.deepcopy(_MEMO[(name, key)])

    return call


def sharing(monkeypatch: pytest.MonkeyPatch) -> dict[str, list[str]]:
    """Replace every binding of :data:`BINDINGS` by its memo (one memo per function)."""
    originals: dict[str, Callable[..., Any]] = {}
    for module, attr in BINDINGS:
        mod = importlib.import_module(module)
        func = getattr(mod, attr)
        func = getattr(func, "__wrapped_by_memo__", func)
        qual = f"{func.__module__}.{func.__qualname__}"
        if qual not in originals:
            originals[qual] = func
        wrapped = memoised(qual, originals[qual])
        wrapped.__wrapped_by_memo__ = originals[qual]  # type: ignore[attr-defined]
        monkeypatch.setattr(mod, attr, wrapped)
    return _CALLS
