"""Machines given as networks in a scenario file: ``[machines.NAME]``.

Each machine is a list of bodies and a list of elements between them (or ground), its crank
throw, the body at the clamp (``beam``), its test grid and, with a valve dashpot, its valve
law::

    [machines.hitch]
    description = "variable-stroke shaker, housing on a compliant three-point hitch"
    crank_throw_in = 2.0
    beam = "rod"
    spring_lb_in = [68]
    added_weight_lb = [0, 35]
    freq_cpm = [325, 408, 457, 498, 535]
    valve_deg = [0, 20, 40, 60, 80]

    [[machines.hitch.bodies]]
    name = "housing"
    mass_lb_s2_in = 0.268

    [[machines.hitch.elements]]
    type = "crank"            # crank, spring, dashpot, valve_dashpot, structural_damping
    a = "housing"
    b = "slide"

See ``docs/scenario-format.md`` for every key.  A bad entry raises :class:`InputError`
naming the file and the key (``machines.hitch.elements[2].b``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from shakerctl.errors import InputError
from shakerctl.model.machine import Grid, NetworkMachine
from shakerctl.model.network import (
    Body,
    CrankLink,
    Dashpot,
    Element,
    Network,
    NetworkError,
    Spring,
    StructuralDamping,
    ValveDashpot,
    validate,
)
from shakerctl.model.params import ValveParams
from shakerctl.model.ranges import VALVE_SCHEMA, Schema, check, check_valve

_MACHINE: Schema = {
    "description": ("str", None, False),
    "crank_throw_in": ("num", "crank_throw_in", True),
    "beam": ("str", None, True),
    "spring_lb_in": ("list", "spring_lb_in", True),
    "added_weight_lb": ("list", "added_weight_lb", True),
    "freq_cpm": ("list", "freq_cpm", True),
    "valve_deg": ("list", "valve_deg", False),
}
_BODY: Schema = {"name": ("str", None, True), "mass_lb_s2_in": ("num", "mass_lb_s2_in", True)}
#: element type -> (class, its own numeric keys: key -> range)
_ELEMENTS: dict[str, tuple[type, dict[str, str]]] = {
    "crank": (CrankLink, {}),
    "spring": (Spring, {"stiffness_lb_in": "spring_lb_in"}),
    "dashpot": (Dashpot, {"damping_lb_s_in": "damping_lb_s_in"}),
    "valve_dashpot": (ValveDashpot, {}),
    "structural_damping": (StructuralDamping, {"damping_ratio": "beam_damping_ratio"}),
}
_REQUIRED = {"dashpot": "damping_lb_s_in", "structural_damping": "damping_ratio"}


def load_networks(raw: Any, path: Path, text: str, taken: set[str]
                  ) -> tuple[dict[str, NetworkMachine], dict[str, Grid]]:
    """The machines of ``[machines]``: name -> :class:`NetworkMachine`, name -> test grid.

    ``taken``: names already used by the file's thesis machines.
    """
    if not isinstance(raw, dict):
        raise InputError("must be a table of machines", path=str(path), key="machines")
    machines: dict[str, NetworkMachine] = {}
    grids: dict[str, Grid] = {}
    for name, table in raw.items():
        where = f"machines.{name}"
        if name in taken:
            raise InputError(f"the name {name!r} is taken by the [{name}] section",
                             path=str(path), key=where)
        if not isinstance(table, dict):
            raise InputError("must be a table", path=str(path), key=where)
        body_raw = table.get("bodies")
        elem_raw = table.get("elements")
        valve_raw = table.get("valve")
        rest = {k: v for k, v in table.items() if k not in ("bodies", "elements", "valve")}
        head = check(rest, _MACHINE, path, f"{where}.", text)
        bodies = tuple(_body(b, path, f"{where}.bodies[{i}]", text)
                       for i, b in enumerate(_list(body_raw, path, f"{where}.bodies")))
        elements = tuple(_element(e, i, path, f"{where}.elements[{i}]", text)
                         for i, e in enumerate(_list(elem_raw, path, f"{where}.elements")))
        net = Network(bodies, elements, head["beam"], head["crank_throw_in"])
        try:
            validate(net, where)
        except NetworkError as exc:
            raise InputError(str(exc), path=str(path), key=exc.key) from None
        valve = None
        valve_deg: tuple[float, ...] = head.get("valve_deg", ())
        if net.has_valve:
            if not isinstance(valve_raw, dict):
                raise InputError("a machine with a valve dashpot needs its valve law",
                                 path=str(path), key=f"{where}.valve")
            if not valve_deg:
                raise InputError("a machine with a valve dashpot needs valve_deg (its test "
                                 "angles)", path=str(path), key=f"{where}.valve_deg")
            vv = check(valve_raw, VALVE_SCHEMA, path, f"{where}.valve.", text)
            check_valve(vv, valve_deg, path, text, f"{where}.valve")
            valve = ValveParams(**vv)
        elif valve_raw is not None or valve_deg:
            key = f"{where}.valve" if valve_raw is not None else f"{where}.valve_deg"
            raise InputError("the machine has no valve dashpot", path=str(path), key=key)
        machines[name] = NetworkMachine(name, net, valve, head.get("description", ""))
        grids[name] = Grid(head["spring_lb_in"], head["added_weight_lb"], head["freq_cpm"],
                           valve_deg)
    return machines, grids


def _list(raw: Any, path: Path, key: str) -> list[dict[str, Any]]:
    if not isinstance(raw, list) or not raw or not all(isinstance(x, dict) for x in raw):
        raise InputError("must be a non-empty array of tables ([[...]])", path=str(path),
                         key=key)
    return raw


def _body(raw: dict[str, Any], path: Path, key: str, text: str) -> Body:
    rest = {k: v for k, v in raw.items() if k != "carries_added_weight"}
    b = check(rest, _BODY, path, f"{key}.", text)
    carries = raw.get("carries_added_weight", False)
    if not isinstance(carries, bool):
        raise InputError("must be true or false", path=str(path),
                         key=f"{key}.carries_added_weight")
    return Body(b["name"], b["mass_lb_s2_in"], carries)


def _element(raw: dict[str, Any], index: int, path: Path, key: str, text: str) -> Element:
    kind = raw.get("type")
    if kind not in _ELEMENTS:
        raise InputError(f"type must be one of {', '.join(_ELEMENTS)}, got {kind!r}",
                         path=str(path), key=f"{key}.type")
    cls, own = _ELEMENTS[kind]
    schema: Schema = {"type": ("str", None, True), "name": ("str", None, False),
                      "a": ("str", None, True), "b": ("str", None, True)}
    schema.update({k: ("num", rng, k == _REQUIRED.get(kind)) for k, rng in own.items()})
    e = check(raw, schema, path, f"{key}.", text)
    values = {k: e[k] for k in own if k in e}
    element: Element = cls(e.get("name", f"{kind} {index}"), e["a"], e["b"], **values)
    return element
