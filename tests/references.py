"""Brute-force references computed once per content and stored under ``tests/data/references/``.

A brute-force time integration takes seconds to a minute a point and gives the same numbers
on every run of the same code.  :func:`stored` keeps each reference as a JSON file with its
**key**: the SHA-256 of the reference's inputs (their ``repr``: the plants, effects and
options as the frozen dataclasses print them), of the source of every module the brute
force runs on (:data:`DEPENDS`: the solvers, the effects, the model, the generator of the
test data and this module) and of the versions of the numerical libraries under it.  A
stored file whose key is the current one is read; otherwise the reference is computed, and
the file written (atomically) for the next run.  A change of the physics, the integrator or
the inputs therefore recomputes the reference, and a stored number never outlives the code
that made it.  ``tests/test_references.py`` checks that :data:`DEPENDS` holds every
``shakerctl`` module the brute force imports, and that a stored reference is the one a
live computation gives, bit for bit.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
REF_DIR = Path(__file__).resolve().parent / "data" / "references"

#: the sources a brute-force reference depends on (folders: every ``.py`` file under them)
DEPENDS = (
    "shakerctl/__init__.py",
    "shakerctl/errors.py",
    "shakerctl/io.py",
    "shakerctl/effects",
    "shakerctl/model",
    "shakerctl/solvers",
    "shakerctl/analyses/__init__.py",
    "shakerctl/analyses/measured.py",
    "tests/__init__.py",
    "tests/closed_forms.py",
    "tests/diagnose_generator.py",
    "tests/references.py",
    "scenarios/kramer1967.toml",
    "scenarios/data/kramer1967_measured.csv",
)

#: the libraries whose code integrates and solves (their versions enter the key)
LIBRARIES = ("numpy", "scipy", "control")


def source_files() -> list[Path]:
    """Every file of :data:`DEPENDS`, sorted."""
    out: set[Path] = set()
    for d in DEPENDS:
        p = ROOT / d
        out.update(p.rglob("*.py") if p.is_dir() else [p])
    return sorted(out)


def code_digest() -> str:
    """SHA-256 of the sources of :data:`DEPENDS` and the versions of :data:`LIBRARIES`."""
    from importlib.metadata import version

    h = hashlib.sha256()
    for p in source_files():
        h.update(p.relative_to(ROOT).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    for lib in LIBRARIES:
        h.update(f"{lib}=={version(lib)}\0".encode())
    return h.hexdigest()


def key_of(inputs: dict[str, Any]) -> str:
    text = json.dumps({k: repr(v) for k, v in sorted(inputs.items())}, sort_keys=True)
    return hashlib.sha256((text + "\0" + code_digest()).encode()).hexdigest()


def _plain(value: Any) -> Any:
    """JSON-ready: floats (NaN and infinities as strings), bools, strings, lists."""
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, int | float):
        f = float(value)
        return f if math.isfinite(f) else repr(f)
    if hasattr(value, "tolist"):
        return _plain(value.tolist())
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    raise TypeError(f"cannot store {type(value).__name__}")


def _unplain(value: Any) -> Any:
    if isinstance(value, str) and value in ("nan", "inf", "-inf"):
        return float(value)
    if isinstance(value, list):
        return [_unplain(v) for v in value]
    return value


def stored(name: str, inputs: dict[str, Any], compute: Callable[[], dict[str, Any]],
           directory: Path = REF_DIR) -> dict[str, Any]:
    """The reference ``name`` of ``inputs``: read when stored under the current key, else
    ``compute()`` (a dict of floats, bools, strings and lists), stored and returned."""
    key = key_of(inputs)
    path = Path(directory) / f"{name}.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        doc = None
    if isinstance(doc, dict) and doc.get("key") == key:
        return {k: _unplain(v) for k, v in doc["value"].items()}
    value = {k: _plain(v) for k, v in compute().items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"key": key, "inputs": {k: repr(v) for k, v in sorted(inputs.items())},
                       "value": value}, indent=1, sort_keys=True) + "\n"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{name}.", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)
    return {k: _unplain(v) for k, v in value.items()}


READINGS = ("stroke_pp_in", "accel_0p_in_s2", "accel_0p_raw_in_s2", "v_rel_amp_in_s",
            "periodic", "method", "n_cycles")


def bruteforce_steady_state(name: str, plant: Any, freq_cpm: float, damping_lb_s_in: Any,
                            effect: Any, measurement: Any, **kw: Any) -> SimpleNamespace:
    """:func:`shakerctl.solvers.steady.simulate_bruteforce` of these inputs, stored: its
    readings (:data:`READINGS`) as attributes."""
    from shakerctl.solvers.steady import simulate_bruteforce

    def compute() -> dict[str, Any]:
        r = simulate_bruteforce(plant, freq_cpm, damping_lb_s_in, effect, measurement, **kw)
        return {k: getattr(r, k) for k in READINGS}

    inputs = {"function": "simulate_bruteforce", "plant": plant, "freq_cpm": float(freq_cpm),
              "damping_lb_s_in": damping_lb_s_in, "effect": effect,
              "measurement": measurement, **kw}
    return SimpleNamespace(**stored(name, inputs, compute))


def bruteforce_batch(name: str, plants: list[Any], freq_cpm: Any, damping: Any, effect: Any,
                     measurement: Any, **kw: Any) -> tuple[list[float], list[float]]:
    """:func:`tests.diagnose_generator.bruteforce_batch` of these inputs, stored:
    ``(stroke_pp_in, accel_0p_in_s2)`` per point."""
    from tests import diagnose_generator as gen

    def compute() -> dict[str, Any]:
        s, a = gen.bruteforce_batch(plants, freq_cpm, damping, effect, measurement, **kw)
        return {"stroke_pp_in": s, "accel_0p_in_s2": a}

    inputs = {"function": "bruteforce_batch", "plants": plants,
              "freq_cpm": [float(f) for f in freq_cpm],
              "damping": None if damping is None else [float(c) for c in damping],
              "effect": effect, "measurement": measurement, **kw}
    r = stored(name, inputs, compute)
    return r["stroke_pp_in"], r["accel_0p_in_s2"]


def generator_simulate(name: str, machine: str, effect: str, params: dict[str, float],
                       points: list[Any], **kw: Any) -> tuple[list[float], list[float]]:
    """:func:`tests.diagnose_generator.simulate` on the test scenario, stored."""
    from tests import diagnose_generator as gen

    def compute() -> dict[str, Any]:
        s, a = gen.simulate(machine, effect, params, gen.test_scenario(), points, **kw)
        return {"stroke_pp_in": s, "accel_0p_in_s2": a}

    inputs = {"function": "simulate", "machine": machine, "effect": effect,
              "params": sorted(params.items()), "points": [tuple(p) for p in points], **kw}
    r = stored(name, inputs, compute)
    return r["stroke_pp_in"], r["accel_0p_in_s2"]
