"""Scenario files (TOML): both machines, the test grids, the measurement model, the data files.

The embedded default is ``scenarios/kramer1967.toml``.  A user's file is validated: a missing
or unknown key, a wrong type, or a non-positive mass or stiffness raises :class:`InputError`
naming the file and the key.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from shakerctl.errors import InputError
from shakerctl.model.params import ConstantMachine, ValveParams, VariableMachine

DEFAULT_NAME = "kramer1967.toml"

# key -> (kind, rule); kinds: "num" float, "list" list of floats, "str", "path"
# rules: "pos" > 0, "nonneg" >= 0, "any"
_Schema = dict[str, tuple[str, str, bool]]  # kind, rule, required

_TOP: _Schema = {"name": ("str", "any", True), "notes": ("str", "any", False)}
_CONSTANT: _Schema = {
    "housing_mass_lb_s2_in": ("num", "pos", True),
    "boom_mass_lb_s2_in": ("num", "pos", True),
    "crank_throw_in": ("num", "pos", True),
    "beam_damping_ratio": ("num", "nonneg", False),
    "spring_lb_in": ("list", "pos", True),
    "added_weight_lb": ("list", "nonneg", True),
    "freq_cpm": ("list", "pos", True),
}
_VARIABLE: _Schema = {
    "housing_mass_lb_s2_in": ("num", "pos", True),
    "slide_mass_lb_s2_in": ("num", "pos", True),
    "rod_mass_lb_s2_in": ("num", "pos", True),
    "crank_throw_in": ("num", "pos", True),
    "beam_damping_ratio": ("num", "nonneg", False),
    "spring_lb_in": ("list", "pos", True),
    "added_weight_lb": ("list", "nonneg", True),
    "freq_cpm": ("list", "pos", True),
    "valve_deg": ("list", "nonneg", True),
}
_VALVE: _Schema = {
    "passage_diameter_in": ("num", "pos", True),
    "closed_deg": ("num", "pos", True),
    "max_deg": ("num", "pos", False),
    "c_floor_lb_s_in": ("num", "nonneg", True),
    "c_orifice_lb_s_in": ("num", "pos", True),
    "leak_area_frac": ("num", "pos", True),
    "area_exponent": ("num", "pos", False),
}
_MEASUREMENT: _Schema = {
    "accel_lowpass_hz": ("num", "pos", True),
    "accel_lowpass_damping_ratio": ("num", "pos", False),
    "stroke_resolution_in": ("num", "pos", True),
    "accel_resolution_in_s2": ("num", "pos", True),
}
_DATA: _Schema = {
    "measured": ("path", "any", False),
    "damping": ("path", "any", False),
    "theory_constant": ("path", "any", False),
    "theory_variable": ("path", "any", False),
}
_SECTIONS = {"constant": _CONSTANT, "variable": _VARIABLE, "measurement": _MEASUREMENT,
             "data": _DATA}


@dataclass(frozen=True)
class Grid:
    """The test grid of one machine (the thesis's test points)."""

    spring_lb_in: tuple[float, ...]
    added_weight_lb: tuple[float, ...]
    freq_cpm: tuple[float, ...]
    valve_deg: tuple[float, ...] = ()


@dataclass(frozen=True)
class MeasurementModel:
    """How the thesis's readings were taken (Kramer (1967), Test Apparatus).

    Acceleration: Endevco accelerometer -> charge amplifier -> Visicorder, modelled as a
    2nd-order low-pass at ``accel_lowpass_hz``; read to ``accel_resolution_in_s2`` (0.25 g).
    Stroke: distance between two bolt heads, read to ``stroke_resolution_in`` (1/32 in).
    """

    accel_lowpass_hz: float = 500.0
    accel_lowpass_damping_ratio: float = 0.7071
    stroke_resolution_in: float = 1.0 / 32.0
    accel_resolution_in_s2: float = 96.5


@dataclass(frozen=True)
class Scenario:
    name: str
    notes: str
    constant: ConstantMachine
    variable: VariableMachine
    constant_grid: Grid
    variable_grid: Grid
    measurement: MeasurementModel
    data: dict[str, Path]
    source: Path

    def machine(self, name: str) -> ConstantMachine | VariableMachine:
        return self.constant if name == "constant" else self.variable

    def grid(self, name: str) -> Grid:
        return self.constant_grid if name == "constant" else self.variable_grid


def default_scenario_path() -> Path:
    """The embedded default scenario (packaged copy, or the source tree's ``scenarios/``)."""
    packaged = resources.files("shakerctl") / "_scenarios" / DEFAULT_NAME
    if packaged.is_file():
        return Path(str(packaged))
    return Path(__file__).resolve().parents[2] / "scenarios" / DEFAULT_NAME


def _check(table: dict[str, Any], schema: _Schema, path: Path, prefix: str) -> dict[str, Any]:
    for key in table:
        if key not in schema:
            known = ", ".join(sorted(schema))
            raise InputError(f"unknown key (known keys: {known})", path=str(path),
                             key=f"{prefix}{key}")
    out: dict[str, Any] = {}
    for key, (kind, rule, required) in schema.items():
        full = f"{prefix}{key}"
        if key not in table:
            if required:
                raise InputError("missing required key", path=str(path), key=full)
            continue
        value = table[key]
        if kind in ("str", "path"):
            if not isinstance(value, str):
                raise InputError(f"must be a string, got {type(value).__name__}",
                                 path=str(path), key=full)
            out[key] = (path.parent / value).resolve() if kind == "path" else value
            continue
        values = value if kind == "list" else [value]
        if kind == "list" and (not isinstance(value, list) or not value):
            raise InputError(f"must be a non-empty list of numbers, got {value!r}",
                             path=str(path), key=full)
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise InputError(f"must be a number, got {v!r} ({type(v).__name__})",
                                 path=str(path), key=full)
            if rule == "pos" and not v > 0:
                raise InputError(f"must be positive, got {v!r}", path=str(path), key=full)
            if rule == "nonneg" and not v >= 0:
                raise InputError(f"must be zero or positive, got {v!r}", path=str(path),
                                 key=full)
        out[key] = tuple(float(v) for v in values) if kind == "list" else float(value)
    return out


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Read and validate a scenario file (the embedded default when ``path`` is None)."""
    p = Path(path) if path is not None else default_scenario_path()
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("scenario file not found", path=str(p)) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", path=str(p)) from None
    top = {k: v for k, v in raw.items() if k not in _SECTIONS}
    for sect in ("constant", "variable", "measurement"):
        if sect not in raw:
            raise InputError("missing required section", path=str(p), key=sect)
    for sect in _SECTIONS:
        if sect in raw and not isinstance(raw[sect], dict):
            raise InputError("must be a table", path=str(p), key=sect)
    t = _check(top, _TOP, p, "")
    variable_raw = dict(raw["variable"])
    valve_raw = variable_raw.pop("valve", None)
    if not isinstance(valve_raw, dict):
        raise InputError("missing required table", path=str(p), key="variable.valve")
    c = _check(raw["constant"], _CONSTANT, p, "constant.")
    v = _check(variable_raw, _VARIABLE, p, "variable.")
    vv = _check(valve_raw, _VALVE, p, "variable.valve.")
    m = _check(raw["measurement"], _MEASUREMENT, p, "measurement.")
    d = _check(raw.get("data", {}), _DATA, p, "data.")
    valve = ValveParams(**vv)
    constant = ConstantMachine(
        housing_mass_lb_s2_in=c["housing_mass_lb_s2_in"],
        boom_mass_lb_s2_in=c["boom_mass_lb_s2_in"],
        crank_throw_in=c["crank_throw_in"],
        beam_damping_ratio=c.get("beam_damping_ratio", 0.0),
    )
    variable = VariableMachine(
        housing_mass_lb_s2_in=v["housing_mass_lb_s2_in"],
        slide_mass_lb_s2_in=v["slide_mass_lb_s2_in"],
        rod_mass_lb_s2_in=v["rod_mass_lb_s2_in"],
        crank_throw_in=v["crank_throw_in"],
        beam_damping_ratio=v.get("beam_damping_ratio", 0.0),
        valve=valve,
    )
    return Scenario(
        name=t["name"],
        notes=t.get("notes", ""),
        constant=constant,
        variable=variable,
        constant_grid=Grid(c["spring_lb_in"], c["added_weight_lb"], c["freq_cpm"]),
        variable_grid=Grid(v["spring_lb_in"], v["added_weight_lb"], v["freq_cpm"],
                           v["valve_deg"]),
        measurement=MeasurementModel(**m),
        data=d,
        source=p.resolve(),
    )
