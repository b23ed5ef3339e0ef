"""Calibrating the valve law to a user's own measurements.

The law (:mod:`shakerctl.model.valve`)::

    C(theta) = c_floor + c_orifice / (a(theta) + a_leak)^n

is fitted by least squares in ``ln C`` to measured damping coefficients, given in one of two
CSV layouts (extra columns, such as ``source``, are ignored)::

    valve_deg,damping_lb_s_in                                       (damping mode)
    valve_deg,freq_cpm,spring_lb_in,added_weight_lb,stroke_pp_in    (stroke mode)

In stroke mode each stroke is turned into a coefficient through the machine's linear model,
with the closed-form inverse :func:`shakerctl.analyses.inverse.solve_damping` (Kramer (1967),
Eq. 10 inverted).  A stroke above the largest one any coefficient gives has no root: the point
is reported with that bound and left out of the fit.  Where the stroke-damping curve is not
monotone a stroke can have two roots; the one kept is the one nearer, in ``ln C``, to the law
fitted to the single-root points -- the law rises monotonically with the angle, so this is the
branch that keeps ``C`` rising as the valve closes.  For the thesis's network the curve is
always monotone (``beta >= 0`` in :mod:`shakerctl.analyses.inverse`), so every stroke below
the bound has one root.

The fit frees ``c_floor_lb_s_in``, ``c_orifice_lb_s_in``, ``leak_area_frac`` and, on request,
``closed_deg``; ``area_exponent``, ``passage_diameter_in`` and ``max_deg`` stay the machine's.
The bounds are the plausible ranges of :data:`shakerctl.model.ranges.RANGES` (``closed_deg``
at most ``max_deg``), so a fitted law always loads back as a scenario's valve table.  Standard
errors and correlations come from the Jacobian at the optimum, scaled by the residual variance
(the lmfit convention); a parameter at a bound is flagged and gets none.

References
----------
Kramer, J. A. (1967). *A hydraulic damping approach to variable stroke tree shaker design.*
Tables 5-6: the damping coefficient the thesis fitted per test point (trial and error on the
mobility result, Eq. 10, to 0.001 in of the test stroke).

The turbulent-orifice law: the pressure drop across an orifice of area ``A`` at flow ``Q`` is
``dp = rho Q^2 / (2 Cd^2 A^2)``, so the damping of the cylinder-valve pair grows as ``1/A^2``
(``n = 2``), linearised about the operating flow.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.measured import csv_rows
from shakerctl.errors import InputError
from shakerctl.io import read_user_text
from shakerctl.model.machine import NetworkMachine
from shakerctl.model.params import ValveParams
from shakerctl.model.ranges import RANGES
from shakerctl.model.valve import FIT_NAMES, LawFit, damping_lb_s_in, fit_law

if TYPE_CHECKING:
    from shakerctl.model.scenario import Scenario

DAMPING_COLUMNS = ("valve_deg", "damping_lb_s_in")
STROKE_COLUMNS = ("valve_deg", "freq_cpm", "spring_lb_in", "added_weight_lb", "stroke_pp_in")
#: the law's parameters a fit can free, in this order
#: more data rows than this are refused; a file larger than MAX_BYTES is refused unread
MAX_ROWS = 10_000
MAX_BYTES = 2_000_000
#: point status: used in the fit; no coefficient gives the stroke; the coefficient is 0 or inf
USED, NO_ROOT, UNUSABLE = "used", "no_root", "unusable"


@dataclass(frozen=True, eq=False)
class ValveMeasurements:
    """The rows of a valve-measurement CSV (arrays of equal length; NaN = column absent)."""

    path: str
    mode: str  #: ``damping`` or ``stroke``
    line: NDArray[np.int64]  #: 1-based line of each row in the file
    valve_deg: NDArray[np.float64]
    damping_lb_s_in: NDArray[np.float64]
    freq_cpm: NDArray[np.float64]
    spring_lb_in: NDArray[np.float64]
    added_weight_lb: NDArray[np.float64]
    stroke_pp_in: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.line)


def _fail(path: str, line: int, column: str | None, message: str) -> InputError:
    where = f"column {column!r}: " if column is not None else ""
    return InputError(f"{where}{message}", path=path, line=line)


def _cell(text: str, path: str, line: int, column: str, max_deg: float) -> float:
    t = text.strip()
    if t == "":
        raise _fail(path, line, column, "a value is required")
    try:
        v = float(t)
    except ValueError:
        raise _fail(path, line, column, f"not a number: {text!r}"[:200]) from None
    if not math.isfinite(v):
        raise _fail(path, line, column, f"not a finite number: {text!r}"[:200])
    if v < 0:
        raise _fail(path, line, column, f"must not be negative, got {t}"[:200])
    if column == "valve_deg" and v > max_deg:
        raise _fail(path, line, column, f"{v:g} deg is outside the valve's travel 0 to "
                    f"max_deg = {max_deg:g} deg")
    if column == "damping_lb_s_in" and v == 0:
        raise _fail(path, line, column, "must be positive (the fit is in ln C)")
    return RANGES[column].check(v, what=f"column {column!r}", path=path, line=line, warn=False)


def parse_measurements(text: str, path: str = "<data>", *,
                       max_deg: float = 90.0) -> ValveMeasurements:
    """Parse valve-measurement CSV text (see the module docstring for the layouts).

    Parameters
    ----------
    text
        The CSV text.
    path
        The file's name, for messages.
    max_deg
        The spool's travel: an angle above it is refused.

    Raises
    ------
    InputError
        Naming the file, the line and the column: no header, a missing column (or both
        layouts at once), a cell that is blank, not a number, negative, outside its plausible
        range (:data:`RANGES`) or, for an angle, outside ``[0, max_deg]``; a zero damping;
        a row with more fields than the header; a quoted field running over a line end.
    """
    physical = list(io.StringIO(text, newline=""))
    reader = csv.reader(physical)
    try:
        header = next(reader)
    except StopIteration:
        raise _fail(path, 1, None, "empty file; expected a header "
                    + ",".join(DAMPING_COLUMNS) + " or " + ",".join(STROKE_COLUMNS)) from None
    except csv.Error as exc:
        raise _fail(path, 1, None, f"not readable as CSV: {exc}") from None
    names = [h.strip() for h in header]
    has_damping = "damping_lb_s_in" in names
    has_stroke = "stroke_pp_in" in names
    if has_damping and has_stroke:
        raise _fail(path, 1, None, "both damping_lb_s_in and stroke_pp_in are given; give "
                    "one layout (damping measured directly, or strokes)")
    mode = "stroke" if has_stroke else "damping"
    columns = STROKE_COLUMNS if has_stroke else DAMPING_COLUMNS
    for col in columns:
        if col not in names:
            raise _fail(path, 1, col, "missing column (expected " + ",".join(DAMPING_COLUMNS)
                        + " or " + ",".join(STROKE_COLUMNS) + ")")
        if names.count(col) > 1:
            raise _fail(path, 1, col, "column given twice")
    idx = {c: names.index(c) for c in columns}
    rows: list[list[float]] = []
    lines: list[int] = []
    for line, cells in csv_rows(reader, path, len(names), [reader.line_num]):
        rows.append([_cell(cells[idx[c]], path, line, c, max_deg) for c in columns])
        lines.append(line)
        if len(rows) > MAX_ROWS:
            raise _fail(path, line, None, f"more than {MAX_ROWS} data rows")
    if not rows:
        raise _fail(path, 2, None, "no data rows")
    a = np.array(rows, dtype=float)
    nan = np.full(len(rows), np.nan)
    by_col = {c: a[:, i] for i, c in enumerate(columns)}
    arrays = {c: by_col.get(c, nan) for c in set(STROKE_COLUMNS + DAMPING_COLUMNS)}
    return ValveMeasurements(path=path, mode=mode, line=np.array(lines, dtype=np.int64),
                             **arrays)


def load_measurements(path: str | Path, *, max_deg: float = 90.0) -> ValveMeasurements:
    """Read and validate a valve-measurement CSV file (see :func:`parse_measurements`)."""
    text = read_user_text(path, "data", MAX_BYTES, encoding="utf-8-sig")
    return parse_measurements(text, str(Path(path)), max_deg=max_deg)


@dataclass(frozen=True)
class ValvedMachine:
    """The machine whose valve is calibrated: its name, its valve law, where that law lives in
    a scenario file (``variable.valve`` or ``machines.NAME.valve``), and the machine (the
    stroke mode's inverse runs through its network)."""

    name: str
    valve: ValveParams
    section: str
    machine: NetworkMachine | None = None


def valved_machine(scenario: Scenario, name: str | None = None) -> ValvedMachine:
    """The scenario's machine with a valve: ``name``, or the ``[variable]`` machine, or the
    only network machine with a valve dashpot.

    Raises
    ------
    InputError
        No such machine, a machine without a valve, or several valved machines and no name.
    """
    valved = [n for n in scenario.machine_names if scenario.machine(n).has_valve]
    if name is None:
        if "variable" in valved:
            name = "variable"
        elif len(valved) == 1:
            name = valved[0]
        else:
            raise InputError("give --machine: the scenario's machines with a valve are "
                             + (", ".join(valved) or "none"), path=str(scenario.source))
    m = scenario.machine(name)
    if not m.has_valve or m.valve is None:
        raise InputError(f"the machine {name!r} has no valve (machines with one: "
                         f"{', '.join(valved) or 'none'})", path=str(scenario.source))
    # where the law sits in the file: the thesis's [variable] table or the machine's network
    section = f"{name}.valve" if name in scenario.thesis else f"machines.{name}.valve"
    return ValvedMachine(name, m.valve, section, m)


@dataclass(frozen=True, eq=False)
class StrokeDamping:
    """Damping coefficients from strokes, per row: the chosen root, the other root (NaN when
    there is one), the largest stroke any coefficient gives, and a status."""

    damping_lb_s_in: NDArray[np.float64]
    damping_alt_lb_s_in: NDArray[np.float64]
    bound_pp_in: NDArray[np.float64]
    status: NDArray[np.str_]  #: ``ok``, ``two_roots``, ``no_root`` or ``unusable``
    message: tuple[str, ...]


def damping_from_strokes(machine: NetworkMachine, meas: ValveMeasurements) -> StrokeDamping:
    """Invert each stroke through the machine's linear model (Kramer (1967), Eq. 10).

    Rows are grouped by their beam spring and added weight (one plant each) and solved with
    :func:`shakerctl.analyses.inverse.solve_damping`.  Of two roots the smaller is kept here;
    :func:`calibrate_valve` then keeps the one nearer the law (see the module docstring).
    """
    from shakerctl.analyses.inverse import STATUS_ABOVE, STATUS_OK, STATUS_TWO, solve_damping

    n = len(meas)
    c = np.full(n, np.nan)
    c_alt = np.full(n, np.nan)
    bound = np.full(n, np.nan)
    status = np.full(n, UNUSABLE, dtype="<U16")
    msg = [""] * n
    configs = {(float(k), float(w)) for k, w in zip(meas.spring_lb_in, meas.added_weight_lb,
                                                     strict=True)}
    for k, w in sorted(configs):
        rows = np.flatnonzero((meas.spring_lb_in == k) & (meas.added_weight_lb == w))
        inv = solve_damping(machine.plant(k, w), meas.freq_cpm[rows], meas.stroke_pp_in[rows])
        for j, i in enumerate(rows):
            st = str(inv.status[j])
            bound[i] = inv.bound_pp_in[j]
            roots = [r for r in inv.roots(j) if 0 < r < math.inf]
            if st == STATUS_ABOVE:
                status[i] = NO_ROOT
                msg[i] = (f"no damping coefficient gives {meas.stroke_pp_in[i]:.4g} in; the "
                          f"largest stroke any gives here is {bound[i]:.4g} in")
            elif st in (STATUS_OK, STATUS_TWO) and roots:
                status[i] = "two_roots" if len(roots) == 2 else "ok"
                c[i] = roots[0]
                c_alt[i] = roots[1] if len(roots) == 2 else np.nan
            else:
                msg[i] = {"zero": "a zero stroke gives C = 0, outside the law",
                          "independent_of_damping": "the stroke does not depend on C here",
                          }.get(st, "the stroke is the rigid-boom limit (C infinite)")
    return StrokeDamping(c, c_alt, bound, status, tuple(msg))


def pick_roots(valve_deg: NDArray[np.float64], sd: StrokeDamping,
               start: ValveParams) -> NDArray[np.float64]:
    """One coefficient per row: the only root, or of two the one nearer in ``ln C`` to the law
    fitted to the single-root rows (``start`` when there are fewer than three of them).

    The law rises monotonically with the angle; the root nearer to it is the branch on which
    ``C`` rises as the valve closes.  NaN where there is no root.
    """
    c = sd.damping_lb_s_in.copy()
    two = np.flatnonzero(sd.status == "two_roots")
    if len(two) == 0:
        return c
    single = sd.status == "ok"
    ref = start
    if single.sum() >= 3:
        ref = fit_law(valve_deg[single], c[single], start).valve
    pred = np.log(damping_lb_s_in(valve_deg[two], ref))
    alt = sd.damping_alt_lb_s_in[two]
    swap = np.abs(np.log(alt) - pred) < np.abs(np.log(c[two]) - pred)
    c[two] = np.where(swap, alt, c[two])
    return c


@dataclass(frozen=True, eq=False)
class ValveFit:
    """The calibration of one machine's valve law to one measurement file.

    ``points`` has one row per CSV row (JSON-ready dicts): its line, angle, inputs, the
    damping (measured or inverted), the fitted law's damping and the ln-residual, and its
    status (``used``, ``no_root``, ``unusable``) with a message where it was left out.
    """

    machine: ValvedMachine
    measurements: ValveMeasurements
    fit: LawFit
    start: ValveParams
    points: tuple[dict[str, Any], ...] = field(default_factory=tuple)

    @property
    def valve(self) -> ValveParams:
        return self.fit.valve

    def summary(self) -> dict[str, Any]:
        """Plain JSON-ready dict: the fitted law, the parameters, the points."""
        fixed = [n for n in FIT_NAMES + ("area_exponent", "passage_diameter_in", "max_deg")
                 if n not in {p.name for p in self.fit.params}]
        status = [p["status"] for p in self.points]
        return {
            "machine": self.machine.name,
            "section": self.machine.section,
            "data": self.measurements.path,
            "mode": self.measurements.mode,
            "law": "C = c_floor + c_orifice / (a + leak_area_frac)^area_exponent",
            "n_rows": len(self.points),
            "n_used": status.count(USED),
            "n_no_root": status.count(NO_ROOT),
            "n_unusable": status.count(UNUSABLE),
            "params": [{**p.summary(), "at_bound": b}
                       for p, b in zip(self.fit.params, self.fit.at_bound, strict=True)],
            "fixed": {n: getattr(self.valve, n) for n in fixed},
            "correlations": dict(self.fit.correlation),
            "rms_log_residual": self.fit.rms_log,
            "valve": {f.name: getattr(self.valve, f.name) for f in fields(ValveParams)},
            "points": [dict(p) for p in self.points],
        }

    def toml_fragment(self) -> str:
        """The fitted law as a scenario's valve table (``[variable.valve]`` or
        ``[machines.NAME.valve]``), with the fit's figures in comments."""
        v = self.valve
        err = {p.name: p.stderr for p in self.fit.params}
        out = [f"# valve law fitted by shakerctl calibrate to {Path(self.measurements.path).name}"
               f" ({self.fit.n_points} points, rms ln-residual {self.fit.rms_log:.4f})",
               f"[{self.machine.section}]"]
        for f in fields(ValveParams):
            val = float(getattr(v, f.name))
            note = ""
            if f.name in err:
                e = err[f.name]
                note = "  # +/- " + (f"{e:.3g}" if e is not None else "? (at a bound)")
            out.append(f"{f.name} = {val!r}{note}")
        return "\n".join(out) + "\n"


def calibrate_valve(meas: ValveMeasurements, machine: ValvedMachine, *,
                    fit_closed: bool = False) -> ValveFit:
    """Fit the machine's valve law to the measurements (see the module docstring).

    Raises
    ------
    InputError
        Stroke mode without the machine's network, or fewer usable points than free
        parameters.
    """
    start = machine.valve
    n = len(meas)
    if meas.mode == "stroke":
        if machine.machine is None:
            raise InputError(f"strokes are turned into damping through the machine's network; "
                             f"for {machine.name!r} give valve_deg,damping_lb_s_in",
                             path=meas.path)
        sd = damping_from_strokes(machine.machine, meas)
        c = pick_roots(meas.valve_deg, sd, start)
        ok = np.isin(sd.status, ("ok", "two_roots"))
    else:
        sd = None
        c = meas.damping_lb_s_in
        ok = np.ones(n, dtype=bool)
    if not ok.any():
        raise InputError("no point gives a damping coefficient: every stroke is above what "
                         "any coefficient gives (see the bound of each row with --json)",
                         path=meas.path)
    try:
        fit = fit_law(meas.valve_deg[ok], c[ok], start, fit_closed=fit_closed)
    except InputError as exc:
        raise InputError(exc.message, path=meas.path) from None
    model = damping_lb_s_in(meas.valve_deg, fit.valve)
    stroke_model = np.full(n, np.nan)
    if sd is not None and machine.machine is not None:
        from shakerctl.analyses.inverse import stroke_vs_damping

        for i in range(n):  # the fitted law's stroke at every row
            plant = machine.machine.plant(meas.spring_lb_in[i], meas.added_weight_lb[i])
            stroke_model[i] = float(stroke_vs_damping(plant, meas.freq_cpm[i], model[i]))
    points = []
    for i in range(n):
        p: dict[str, Any] = {"line": int(meas.line[i]), "valve_deg": float(meas.valve_deg[i])}
        if sd is not None:
            p.update(freq_cpm=float(meas.freq_cpm[i]), spring_lb_in=float(meas.spring_lb_in[i]),
                     added_weight_lb=float(meas.added_weight_lb[i]),
                     stroke_pp_in=float(meas.stroke_pp_in[i]),
                     stroke_model_pp_in=float(stroke_model[i]),
                     stroke_bound_pp_in=float(sd.bound_pp_in[i]),
                     damping_roots_lb_s_in=[float(x) for x in
                                            (sd.damping_lb_s_in[i], sd.damping_alt_lb_s_in[i])
                                            if np.isfinite(x)])
        p.update(damping_lb_s_in=float(c[i]), damping_model_lb_s_in=float(model[i]),
                 log_residual=float(np.log(c[i] / model[i])) if ok[i] else None,
                 status=USED if ok[i] or sd is None else str(sd.status[i]),
                 message="" if ok[i] or sd is None else sd.message[i])
        points.append(p)
    return ValveFit(machine, meas, fit, start, tuple(points))
