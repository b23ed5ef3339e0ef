"""The plausible range of every physical quantity, and the checks of a scenario's keys.

:data:`RANGES` is the one table of plausible values: the scenario loader, the measured-data
loader and the command-line options all check against it (documented in
``docs/scenario-format.md``).  :func:`check` validates one table of a scenario file against
its schema, naming the file, the line and the key of a bad value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shakerctl.errors import InputError, warn_input
from shakerctl.model.params import G_IN_S2, ValveParams

#: a scenario list (spring_lb_in, added_weight_lb, freq_cpm, valve_deg) longer than this is refused
MAX_LIST_LENGTH = 10_000


def _span(lo: float, hi: float, unit: str) -> str:
    return f"{lo:g} to {hi:g}" + (f" {unit}" if unit else "")


@dataclass(frozen=True)
class Range:
    """The plausible range of one physical quantity.

    A value outside ``[lo, hi]`` (or not finite) is refused; a value inside it but outside
    ``[typical_lo, typical_hi]`` is accepted with a warning.
    """

    lo: float
    hi: float
    typical_lo: float
    typical_hi: float
    unit: str
    why: str
    #: for a value above the typical range, what it would be if it were another quantity (a
    #: weight typed where a mass belongs): a clause with ``{value}`` and ``{converted}``, the
    #: value times :attr:`above_factor`; given only where the converted value is plausible
    above_hint: str = ""
    above_factor: float = 1.0

    def span(self) -> str:
        """``lo to hi unit``, for messages."""
        return _span(self.lo, self.hi, self.unit)

    def typical(self) -> str:
        """``typical_lo to typical_hi unit``, for messages."""
        return _span(self.typical_lo, self.typical_hi, self.unit)

    def check(self, value: float, *, what: str | None = None, path: str | None = None,
              line: int | None = None, key: str | None = None, warn: bool = True) -> float:
        """Return ``float(value)`` if it lies in ``[lo, hi]``, else raise :class:`InputError`.

        ``what`` (an option name such as ``--freq``, or a CSV column) starts the message.
        A value outside the typical range emits an :class:`InputWarning` (unless ``warn`` is
        False; :meth:`is_typical` tells the caller).
        """
        head = f"{what}: " if what else ""
        v = value
        if not (isinstance(v, int | float) and not isinstance(v, bool)):
            raise InputError(f"{head}must be a number, got {v!r}", path=path, line=line, key=key)
        unit = f" {self.unit}" if self.unit else ""
        shown = f"{v:g}{unit}" if isinstance(v, float) or abs(v) < 10**15 else "a huge integer"
        if isinstance(v, float) and not math.isfinite(v):
            raise InputError(f"{head}must be a finite number ({self.span()}), got {v!r}",
                             path=path, line=line, key=key)
        if self.lo > 0 and v <= 0:
            raise InputError(f"{head}must be positive (plausible range {self.span()}), "
                             f"got {shown}", path=path, line=line, key=key)
        if self.lo == 0 and v < 0:
            raise InputError(f"{head}must be zero or positive (plausible range {self.span()}), "
                             f"got {shown}", path=path, line=line, key=key)
        if not self.lo <= v <= self.hi:
            raise InputError(f"{head}{shown} is outside the plausible range {self.span()} "
                             f"({self.why}){self._hint(v)}", path=path, line=line, key=key)
        f = float(v)
        if warn and not self.is_typical(f):
            warn_input(f"{head}{f:g}{unit} is unusual (typical {self.typical()})"
                       f"{self._hint(f)}; using it", path=path, line=line, key=key)
        return f

    def _hint(self, value: float) -> str:
        """The :attr:`above_hint` of a value above the typical range, as a clause."""
        converted = value * self.above_factor
        if not self.above_hint or not value > self.typical_hi or not (
                self.lo <= converted <= self.hi):
            return ""
        return "; " + self.above_hint.format(value=value, converted=converted)

    def is_typical(self, value: float) -> bool:
        """Whether ``value`` lies in the typical range (no warning)."""
        return self.typical_lo <= value <= self.typical_hi


_MASS = Range(1e-3, 100.0, 0.01, 10.0, "lb-s^2/in",
              "a shaker part weighing 0.4 lb to 38,600 lb",
              above_hint="if {value:g} is the part's weight in lb, its mass is {value:g} / "
                         "386.1 in/s^2 = {converted:.4g} lb-s^2/in", above_factor=1.0 / G_IN_S2)
#: quantity -> plausible range.  Keys are the names of the scenario keys, CSV columns and
#: option values they check (documented in docs/scenario-format.md).
RANGES: dict[str, Range] = {
    "mass_lb_s2_in": _MASS,
    "crank_throw_in": Range(0.05, 24.0, 0.25, 6.0, "in", "a crankshaft throw"),
    "beam_damping_ratio": Range(0.0, 1.0, 0.0, 0.2, "",
                                "a damping ratio of a structure, below critical"),
    "spring_lb_in": Range(0.1, 1e6, 1.0, 1e4, "lb/in", "a limb or test-beam spring"),
    "added_weight_lb": Range(0.0, 1e4, 0.0, 500.0, "lb", "a weight clamped to the limb"),
    "freq_cpm": Range(1.0, 1e4, 60.0, 3000.0, "cpm",
                      "a crank speed a tractor drive can reach"),
    "valve_deg": Range(0.0, 180.0, 0.0, 180.0, "deg", "an angle of the spool's travel"),
    "damping_lb_s_in": Range(0.0, 1e5, 0.0, 1e3, "lb-s/in",
                             "a damping coefficient of a hydraulic cylinder and valve"),
    "passage_diameter_in": Range(0.05, 12.0, 0.25, 4.0, "in", "a valve passage"),
    "closed_deg": Range(1.0, 180.0, 30.0, 120.0, "deg",
                        "the spool angle that closes the passages, inside its travel"),
    "max_deg": Range(1.0, 180.0, 45.0, 180.0, "deg", "the spool's travel"),
    "c_floor_lb_s_in": Range(0.0, 1e4, 0.0, 100.0, "lb-s/in", "the open-valve damping"),
    "c_orifice_lb_s_in": Range(1e-6, 1e3, 1e-4, 10.0, "lb-s/in",
                               "the orifice coefficient of the valve law"),
    "leak_area_frac": Range(1e-6, 1.0, 1e-3, 0.2, "",
                            "a leak area as a fraction of one passage"),
    "area_exponent": Range(0.5, 3.0, 1.0, 2.0, "",
                           "an orifice-law exponent (1 laminar, 2 turbulent)"),
    "accel_lowpass_hz": Range(1.0, 1e5, 50.0, 1e4, "Hz", "a recording bandwidth"),
    "accel_lowpass_damping_ratio": Range(0.05, 2.0, 0.3, 1.0, "",
                                         "a damping ratio of a recording low-pass"),
    "stroke_resolution_in": Range(1e-6, 1.0, 1e-4, 0.25, "in", "a stroke gauge's resolution"),
    "accel_resolution_in_s2": Range(1e-3, 1e4, 0.1, 1e3, "in/s^2",
                                    "an acceleration record's resolution"),
    "stroke_pp_in": Range(0.0, 100.0, 0.0, 12.0, "in", "a peak-to-peak stroke of a limb"),
    "accel_0p_in_s2": Range(0.0, 1e6, 0.0, 1e5, "in/s^2",
                            "a zero-to-peak limb acceleration (about 2,600 g at most)"),
    "valve_rate_deg_s": Range(0.01, 1e4, 1.0, 360.0, "deg/s", "a valve actuator's slew rate"),
}

# key -> (kind, range, required); kinds: "num" a number, "list" a list of numbers, "str",
# "path" (relative to the scenario file); range: a key of RANGES (numbers only)
Schema = dict[str, tuple[str, str | None, bool]]

def line_of(text: str, section: str, key: str) -> int | None:
    """Line (1-based) where ``key`` is set in the table ``[section]`` ('' = top level)."""
    current = ""
    for n, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if s.startswith("[") and not s.startswith("[["):
            current = s.strip("[]").strip()
        elif current == section and (s.startswith(f"{key} ") or s.startswith(f"{key}=")):
            return n
    return None


def check(table: dict[str, Any], schema: Schema, path: Path, prefix: str,
           text: str) -> dict[str, Any]:
    section = prefix.rstrip(".")
    for key in table:
        if key not in schema:
            known = ", ".join(sorted(schema))
            raise InputError(f"unknown key (known keys: {known})", path=str(path),
                             line=line_of(text, section, key), key=f"{prefix}{key}")
    out: dict[str, Any] = {}
    for key, (kind, rng, required) in schema.items():
        full = f"{prefix}{key}"
        if key not in table:
            if required:
                raise InputError("missing required key", path=str(path), key=full)
            continue
        value = table[key]
        line = line_of(text, section, key)
        if kind in ("str", "path"):
            if not isinstance(value, str):
                raise InputError(f"must be a string, got {type(value).__name__}",
                                 path=str(path), line=line, key=full)
            if kind == "path" and (value.strip() == "" or "\x00" in value):
                raise InputError(f"must name a file, got {value!r}", path=str(path), line=line,
                                 key=full)
            out[key] = (path.parent / value).resolve() if kind == "path" else value
            continue
        if kind == "names":
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise InputError(f"must be a list of names, got {value!r}"[:200],
                                 path=str(path), line=line, key=full)
            out[key] = tuple(value)
            continue
        assert rng is not None
        if kind == "list":
            if not isinstance(value, list) or not value:
                raise InputError(f"must be a non-empty list of numbers, got {value!r}"[:200],
                                 path=str(path), line=line, key=full)
            if len(value) > MAX_LIST_LENGTH:
                raise InputError(f"{len(value)} values, above the limit of {MAX_LIST_LENGTH}",
                                 path=str(path), line=line, key=full)
        values = value if kind == "list" else [value]
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise InputError(f"must be a number, got {v!r} ({type(v).__name__})"[:200],
                                 path=str(path), line=line, key=full)
        checked = tuple(RANGES[rng].check(v, path=str(path), line=line, key=full)
                        for v in values)
        out[key] = checked if kind == "list" else checked[0]
    return out




#: the keys of a valve law table (``[variable.valve]``, ``[machines.NAME.valve]``)
VALVE_SCHEMA: Schema = {
    "passage_diameter_in": ("num", "passage_diameter_in", True),
    "closed_deg": ("num", "closed_deg", True),
    "max_deg": ("num", "max_deg", False),
    "c_floor_lb_s_in": ("num", "c_floor_lb_s_in", True),
    "c_orifice_lb_s_in": ("num", "c_orifice_lb_s_in", True),
    "leak_area_frac": ("num", "leak_area_frac", True),
    "area_exponent": ("num", "area_exponent", False),
}


def check_valve(vv: dict[str, Any], valve_deg: tuple[float, ...], path: Path,
                text: str, sect: str = "variable.valve") -> None:
    """Checks across the valve's keys: the closure inside the travel, the grid's angles inside
    the travel, a finite closed-valve damping inside its range."""
    defaults = ValveParams()
    closed = vv["closed_deg"]
    travel = vv.get("max_deg", defaults.max_deg)
    if closed > travel:
        key = "max_deg" if "max_deg" in vv else "closed_deg"
        raise InputError(f"the valve closes at closed_deg = {closed:g} deg, outside its travel "
                         f"0 to max_deg = {travel:g} deg (closed_deg must not exceed max_deg)",
                         path=str(path), line=line_of(text, sect, key), key=f"{sect}.{key}")
    over = [a for a in valve_deg if a > travel]
    if over:
        raise InputError(f"{over[0]:g} deg is outside the valve's travel 0 to max_deg = "
                         f"{travel:g} deg", path=str(path),
                         line=line_of(text, sect.rsplit(".", 1)[0], "valve_deg"),
                         key=f"{sect.rsplit('.', 1)[0]}.valve_deg")
    n = vv.get("area_exponent", defaults.area_exponent)
    closed_c = vv["c_floor_lb_s_in"] + vv["c_orifice_lb_s_in"] / vv["leak_area_frac"] ** n
    rng = RANGES["damping_lb_s_in"]
    if not closed_c <= rng.hi:
        raise InputError(f"the closed-valve damping c_floor + c_orifice / leak_area_frac^"
                         f"area_exponent = {closed_c:.4g} lb-s/in is outside the plausible "
                         f"range {rng.span()}", path=str(path),
                         line=line_of(text, sect, "leak_area_frac"), key=f"{sect}.leak_area_frac")


