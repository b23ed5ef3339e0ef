"""The report's building blocks and the machines-and-models section (from the model core).

A section is a list of blocks (paragraphs, tables, figures, preformatted equations); the
template renders them, escaping every piece of text.  Numbers are formatted by :func:`fmt`,
the one formatter of the report: one format per quantity, chosen by the quantity's field name
(strokes to 0.0001 in, accelerations to 0.1 in/s^2, relative residuals in percent, settings as
set).  Table headers are plain words with units (:func:`label`); each header cell keeps its
field name in ``data-field``, and tests compare report cells with ``fmt(value, field)`` of the
CLI's JSON.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shakerctl.model.linear import statespace
from shakerctl.model.scenario import Scenario
from shakerctl.model.valve import damping_lb_s_in, open_area_fraction
from shakerctl.report import figures

SIG = 4

SETTINGS = ("freq_cpm", "spring_lb_in", "added_weight_lb", "valve_deg")
"""Fields that are settings of a test point: shown as set (``325``, ``457.5``)."""


def quantity(field_name: str) -> str:
    """The kind of quantity a field holds, which sets its format.

    ``setting``, ``stroke`` (in), ``accel`` (in/s^2), ``relative`` (a fraction, shown in
    percent), ``seconds``, ``32nds`` or ``number`` (4 significant digits).
    """
    f = field_name
    if f in SETTINGS or f.endswith(("_cpm", "_deg", "_lo", "_hi")) and "damping" not in f:
        return "setting"
    if f.endswith("_in_s2"):
        return "accel"
    if "rel" in f.split("_") or f.endswith("_rel"):
        return "relative"
    if f.endswith("_32nds"):
        return "32nds"
    if f.endswith("_in") and not f.endswith("_lb_s_in") and not f.endswith("_lb_in"):
        return "stroke"
    if f.endswith("_s") and not f.endswith("_lb_s"):
        return "seconds"
    return "number"


def fmt(value: Any, field_name: str = "", sig: int = SIG) -> str:
    """One number as report text, in the format of its quantity (:func:`quantity`).

    Without a field name: ``sig`` significant digits, no exponent between 1e-3 and 1e6.
    ``None`` and non-finite values show as an em dash; booleans as yes/no; strings as is.
    """
    if value is None:
        return "\u2014"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value
    if isinstance(value, int | np.integer):
        return str(int(value))
    v = float(value)
    if not math.isfinite(v):
        return "\u2014"
    kind = quantity(field_name) if field_name else "number"
    if kind == "setting":
        text = f"{v:.2f}".rstrip("0").rstrip(".")
    elif kind == "stroke":
        text = f"{v:.4f}"
    elif kind == "accel":
        text = f"{v:.1f}"
    elif kind == "32nds":
        text = f"{v:.2f}"
    elif kind == "relative":
        return _percent(v)
    elif kind == "seconds":
        return _significant(v, 3)
    else:
        return _significant(v, sig)
    return "0" if float(text) == 0.0 else text


def _significant(v: float, sig: int) -> str:
    if v == 0.0:
        return "0"
    a = abs(v)
    if 1e-3 <= a < 1e6:
        decimals = max(sig - 1 - math.floor(math.log10(a)), 0)
        text = f"{v:.{decimals}f}"
        return "0" if float(text) == 0.0 else text
    return f"{v:.{sig - 1}e}"


def _percent(v: float) -> str:
    """A fraction in percent, 3 significant digits (at least 2 decimals)."""
    p = 100.0 * v
    if p == 0.0:
        return "0 %"
    decimals = max(3 - 1 - math.floor(math.log10(abs(p))), 0)
    return f"{p:.{min(decimals, 4)}f} %"


LABELS: dict[str, str] = {
    "freq_cpm": "crank speed (cpm)",
    "spring_lb_in": "beam spring K (lb/in)",
    "added_weight_lb": "added weight (lb)",
    "valve_deg": "valve angle (deg)",
    "damping_lb_s_in": "damping C (lb-s/in)",
    "stroke_pp_in": "stroke p-p (in)",
    "accel_0p_in_s2": "acceleration 0-p (in/s^2)",
    "phase_deg": "phase, beam vs crank (deg)",
    "stroke_thesis_pp_in": "stroke, thesis (in)",
    "stroke_model_pp_in": "stroke, this model (in)",
    "stroke_residual_in": "stroke residual, thesis - model (in)",
    "accel_thesis_0p_in_s2": "acceleration, thesis (in/s^2)",
    "accel_model_0p_in_s2": "acceleration, this model (in/s^2)",
    "accel_rel_residual": "acceleration residual, thesis - model",
    "damping_thesis_lb_s_in": "C printed (lb-s/in)",
    "stroke_measured_pp_in": "stroke, measured (in)",
    "stroke_from_printed_pp_in": "stroke with printed C (in)",
    "residual_in": "stroke residual, measured - with printed C (in)",
    "residual_32nds": "residual (1/32 in steps)",
    "damping_inverse_lb_s_in": "C from measured stroke (lb-s/in)",
    "damping_rel_deviation": "C from measured / printed - 1",
    "inverse_status": "inverse",
    "consistent_printed": "within printed precision",
    "apparent_freq_cpm": "crank speed the printed C fits (cpm)",
    "stroke_td_pp_in": "stroke, simulation (in)",
    "stroke_frf_pp_in": "stroke, frequency response (in)",
    "accel_td_0p_in_s2": "acceleration, simulation (in/s^2)",
    "accel_frf_0p_in_s2": "acceleration, frequency response (in/s^2)",
    "stroke_model_residual_in": "stroke residual, measured - model (in)",
    "stroke_thesis_residual_in": "stroke residual, measured - thesis (in)",
    "accel_measured_0p_in_s2": "acceleration, measured (in/s^2)",
    "accel_model_rel_residual": "acceleration residual, measured - model",
    "accel_thesis_rel_residual": "acceleration residual, measured - thesis",
    "damping_valve_lb_s_in": "C from the valve law (lb-s/in)",
    "stroke_valve_pp_in": "stroke with the valve law (in)",
    "accel_valve_0p_in_s2": "acceleration with the valve law (in/s^2)",
    "stroke_bound_pp_in": "largest viscous stroke (in)",
    "explanation": "explanation",
    "note": "note",
    "points": "points",
    "mean_rel_deviation": "mean stroke residual, with printed C - measured (relative)",
    "apparent_freq_min": "fitting crank speed, lowest (cpm)",
    "apparent_freq_max": "fitting crank speed, highest (cpm)",
    "common_freq_lo": "common band from (cpm)",
    "common_freq_hi": "common band to (cpm)",
    "common_freq_exists": "common band exists",
    "nominal_in_common_band": "nominal speed in the band",
    "stroke_rms_in": "stroke RMS residual (in)",
    "accel_log_rms": "acceleration RMS log residual",
    "cv_stroke_rms_in": "cross-validated stroke RMS residual (in)",
    "score": "score",
    "effect": "cause",
    "params": "fitted parameters",
    "stroke_rms_ratio": "stroke RMS, baseline / extended",
    "accel_log_rms_ratio": "acceleration log RMS, baseline / extended",
    "cv_stroke_rms_ratio": "cross-validated stroke RMS, baseline / extended",
    "rms_error_in": "RMS tracking error (in)",
    "rms_error_rel": "RMS tracking error / end stroke",
    "max_error_in": "largest error (in)",
    "max_rate_deg_s": "largest slew rate (deg/s)",
    "t_s": "time (s)",
    "model": "verification model",
    "profile": "ramp profile",
    "target_start_pp_in": "target start (in p-p)",
    "target_end_pp_in": "target end (in p-p)",
    "ramp_s": "ramp (s)",
    "hold_s": "hold (s)",
    "reachable_low_pp_in": "reachable, lowest (in p-p)",
    "reachable_high_pp_in": "reachable, highest (in p-p)",
    "rate_limit_deg_s": "slew limit (deg/s)",
    "solver": "solver",
    "scp_iterations": "SCP iterations",
    "status": "status",
    "program": "program",
    "target_pp_in": "target stroke (in)",
    "predicted_pp_in": "predicted stroke (in)",
    "simulated_pp_in": "simulated stroke (in)",
    "table4_worst_stroke_error_in": "Table 4: largest stroke residual (in)",
    "table4_worst_accel_rel_error": "Table 4: largest acceleration residual",
    "tables56_worst_damping_rel_deviation": "Tables 5-6: largest C difference, inverse vs "
                                            "printed",
    "tables56_worst_stroke_deviation_in": "Tables 5-6: largest stroke residual with the "
                                          "printed C (in)",
    "table7_worst_stroke_td_vs_thesis_in": "Table 7: largest stroke difference, simulation vs "
                                           "thesis (in)",
    "table7_worst_stroke_td_vs_frf_rel": "Table 7: largest stroke difference, simulation vs "
                                         "frequency response",
    "table7_worst_accel_td_vs_frf_rel": "Table 7: largest acceleration difference, "
                                        "simulation vs frequency response",
}

_UNITS = (("_pp_in", " p-p (in)"), ("_0p_in_s2", " 0-p (in/s^2)"), ("_in_s2", " (in/s^2)"),
          ("_lb_s_in", " (lb-s/in)"), ("_lb_in", " (lb/in)"), ("_cpm", " (cpm)"),
          ("_deg_s", " (deg/s)"), ("_deg", " (deg)"), ("_lb", " (lb)"), ("_in", " (in)"),
          ("_s", " (s)"))


def label(field_name: str) -> str:
    """The header of a field: plain words and its unit (``stroke p-p (in)``)."""
    if field_name in LABELS:
        return LABELS[field_name]
    text = field_name
    unit = ""
    for suffix, u in _UNITS:
        if text.endswith(suffix):
            text, unit = text[: -len(suffix)], u
            break
    text = re.sub(r"\brel\b", "relative", text.replace("_", " ")).strip()
    return (text + unit).strip()


# --- blocks ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Para:
    text: str
    kind: str = "p"  # "p", "note", "missing", "finding"


@dataclass(frozen=True)
class Table:
    """A table as the template renders it (every cell already text).

    ``fields``: per column, the field name it shows (``data-field`` of the header, ``""``
    for none); ``row_keys``: per row, the field name of a quantity/value table's row
    (``data-field`` of its first cell).
    """

    caption: str
    headers: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""
    key: str = ""  # stable id (``data-key``) for tests and links
    fields: tuple[str, ...] = ()
    row_keys: tuple[str, ...] = ()


@dataclass(frozen=True)
class Fig:
    uri: str
    caption: str
    alt: str = ""


@dataclass(frozen=True)
class Pre:
    text: str
    caption: str = ""


Block = Para | Table | Fig | Pre


@dataclass
class Section:
    """One section of the report; ``sources`` names the result objects it reads."""

    id: str
    title: str
    blocks: list[Block] = field(default_factory=list)
    sources: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    subsections: list[Section] = field(default_factory=list)

    def add(self, *blocks: Block) -> Section:
        self.blocks.extend(blocks)
        return self

    def status(self) -> str:
        if not self.missing:
            return "complete"
        return "partial" if self.sources else "missing"


def _is_field(name: str) -> bool:
    return name in LABELS or "_" in name


def table(caption: str, headers: Sequence[str], rows: Iterable[Sequence[Any]], note: str = "",
          key: str = "") -> Table:
    """A table with every cell formatted by :func:`fmt`.

    A header that is a field name (``stroke_pp_in``) is shown as its :func:`label` and its
    column formatted as that quantity; any other header is shown as given.
    """
    fields = tuple(h if _is_field(h) else "" for h in headers)
    shown = tuple(label(h) if f else h for h, f in zip(headers, fields, strict=True))
    body = tuple(tuple(fmt(c, f) for c, f in zip(r, fields, strict=True)) for r in rows)
    return Table(caption, shown, body, note, key, fields if any(fields) else ())


def kv_table(caption: str, items: Iterable[tuple[str, Any]], note: str = "",
             key: str = "") -> Table:
    """A quantity/value table of fields: each row its :func:`label` and formatted value."""
    pairs = list(items)
    return Table(caption, ("quantity", "value"),
                 tuple((label(k), fmt(v, k)) for k, v in pairs), note, key,
                 row_keys=tuple(k for k, _ in pairs))


def figure(fig: Any, caption: str, alt: str = "") -> Fig:
    return Fig(figures.figure_uri(fig), caption, alt or caption)


# --- generic rendering of a summary() dict --------------------------------------------------

def _scalar(v: Any) -> bool:
    return v is None or isinstance(v, str | int | float | bool | np.generic)


def summary_blocks(summary: Mapping[str, Any], caption: str, key: str = "",
                   skip: Iterable[str] = (), max_rows: int = 200) -> list[Block]:
    """Render a JSON-ready summary as tables: scalars in one key/value table, each list of
    records as its own table, nested mappings recursively.  Nothing is computed."""
    skip = set(skip)
    blocks: list[Block] = []
    scalars: list[tuple[str, Any]] = []
    for k, v in summary.items():
        if k in skip:
            continue
        if _scalar(v):
            scalars.append((k, v))
        elif isinstance(v, Mapping):
            blocks.extend(summary_blocks(v, f"{caption}: {label(k)}",
                                         f"{key}.{k}" if key else k, max_rows=max_rows))
        elif isinstance(v, list | tuple) and v and all(isinstance(r, Mapping) for r in v):
            cols: list[str] = []
            for r in v:
                for c, cv in r.items():
                    if c not in cols and _scalar(cv):
                        cols.append(c)
            rows = [[r.get(c) for c in cols] for r in v[:max_rows]]
            note = f"first {max_rows} of {len(v)} rows" if len(v) > max_rows else ""
            if cols:
                blocks.append(table(f"{caption}: {label(k)}", cols, rows, note,
                                    f"{key}.{k}" if key else k))
        elif isinstance(v, list | tuple) and all(_scalar(x) for x in v):
            text = ", ".join(fmt(x, k) for x in v) if len(v) <= 16 else f"{len(v)} values"
            scalars.append((k, text or "(none)"))
    if scalars:
        blocks.insert(0, kv_table(caption, scalars, "", key or "summary"))
    return blocks


# --- the machines and their models ---------------------------------------------------------

EQUATIONS = """\
Input: crank displacement u(t) = x_boom - x_housing = R sin(wt)      (Kramer (1967), Eq. 1)

Constant stroke (Wagco), Eq. 6 with beam damping c_b:
    (M1 + M2) x2'' + c_b x2' + K x2 = M1 u''
    H(jw) = X2/U = M1 (jw)^2 / ((M1 + M2)(jw)^2 + c_b jw + K)          (Eq. 3, 8)

Variable stroke, Eq. 14-15 with beam damping c_b:
    (M1 + M2) x2'' + C (x2' - x3') = M1 u''
    M3 x3'' + C (x3' - x2') + c_b x3' + K x3 = 0
    H(jw) = X3/U = M1 C s^2 / ((Mt s + C)(M3 s^2 + (C + c_b) s + K) - C^2 s),
            s = jw, Mt = M1 + M2                                        (Eq. 10)

Stroke (peak to peak)       = 2 R |H(jw)|
Acceleration (zero to peak) = w^2 R |H(jw)|                              (Eq. 4, 11)
Valve law (this project's, calibrated to Tables 5-6):
    C(theta) = c_floor + c_orifice / (a(theta) + a_leak)^n,  a = open-area fraction
"""


def _param_rows(scn: Scenario) -> tuple[list[list[Any]], list[list[Any]]]:
    c, v, cg, vg = scn.constant, scn.variable, scn.constant_grid, scn.variable_grid

    def lst(xs: Sequence[float]) -> str:
        return ", ".join(fmt(x, "freq_cpm") for x in xs)

    const: list[list[Any]] = [
        ["M1", "housing mass", c.housing_mass_lb_s2_in, "lb-s^2/in"],
        ["M2", "boom + beam mass (no added weight)", c.boom_mass_lb_s2_in, "lb-s^2/in"],
        ["R", "crank throw", c.crank_throw_in, "in"],
        ["zeta_b", "beam damping ratio", c.beam_damping_ratio, "-"],
        ["K", "beam spring constants tested", lst(cg.spring_lb_in), "lb/in"],
        ["W", "added weights tested", lst(cg.added_weight_lb), "lb"],
        ["f", "test frequencies", lst(cg.freq_cpm), "cpm"],
    ]
    var: list[list[Any]] = [
        ["M1", "housing mass", v.housing_mass_lb_s2_in, "lb-s^2/in"],
        ["M2", "slide + cylinder barrel mass", v.slide_mass_lb_s2_in, "lb-s^2/in"],
        ["M3", "piston rod + beam mass (no added weight)", v.rod_mass_lb_s2_in, "lb-s^2/in"],
        ["R", "crank throw", v.crank_throw_in, "in"],
        ["zeta_b", "beam damping ratio", v.beam_damping_ratio, "-"],
        ["K", "beam spring constants tested", lst(vg.spring_lb_in), "lb/in"],
        ["W", "added weights tested", lst(vg.added_weight_lb), "lb"],
        ["f", "test frequencies", lst(vg.freq_cpm), "cpm"],
        ["theta", "valve angles tested", lst(vg.valve_deg), "deg"],
        ["d", "valve passage diameter", v.valve.passage_diameter_in, "in"],
        ["theta_c", "valve closing angle", v.valve.closed_deg, "deg"],
        ["c_floor", "open-valve damping", v.valve.c_floor_lb_s_in, "lb-s/in"],
        ["c_orifice", "orifice damping coefficient", v.valve.c_orifice_lb_s_in, "lb-s/in"],
        ["a_leak", "closed-valve leak area fraction", v.valve.leak_area_frac, "-"],
        ["n", "area exponent", v.valve.area_exponent, "-"],
    ]
    return const, var


def _matrix_table(caption: str, m: np.ndarray, rows: Sequence[str], cols: Sequence[str],
                  key: str) -> Table:
    return table(caption, ["", *cols], [[r, *map(float, m[i])] for i, r in enumerate(rows)],
                 key=key)


def _statespace_blocks(scn: Scenario) -> list[Block]:
    blocks: list[Block] = []
    k_c = scn.constant_grid.spring_lb_in[0]
    pc = scn.constant.plant(k_c, 0.0)
    sc = statespace(pc)
    states, outs = ["z", "p"], ["x_beam", "x_housing"]
    blocks.append(Para(f"Constant machine, K = {fmt(k_c, 'spring_lb_in')} lb/in, no added "
                       "weight: states z = M1 x1 + M2 x2 (momentum-like), p = z' + c_b x2; "
                       "input u (in)."))
    for name, m, r, cl in (("A", sc.A, states, states), ("B", sc.B, states, ["u"]),
                           ("C", sc.C, outs, states), ("D", sc.D, outs, ["u"])):
        blocks.append(_matrix_table(f"Constant machine: {name}", np.asarray(m), r, cl,
                                    f"ss.constant.{name}"))
    k_v = scn.variable_grid.spring_lb_in[0]
    theta = 50.0 if 50.0 in scn.variable_grid.valve_deg else scn.variable_grid.valve_deg[0]
    cdamp = float(damping_lb_s_in(theta, scn.variable.valve))
    pv = scn.variable.plant(k_v, 0.0)
    sv = statespace(pv, cdamp)
    states, outs = ["z", "x3", "y"], ["x_beam", "x_slide", "x_housing", "x_piston"]
    blocks.append(Para(f"Variable machine, K = {fmt(k_v, 'spring_lb_in')} lb/in, no added "
                       f"weight, valve {fmt(theta, 'valve_deg')} deg (C = {fmt(cdamp)} lb-s/in "
                       "from the valve law): states z, x3 (beam), "
                       "y = M3 x3' + c_b x3 - C (x2 - x3)."))
    for name, m, r, cl in (("A", sv.A, states, states), ("B", sv.B, states, ["u"]),
                           ("C", sv.C, outs, states), ("D", sv.D, outs, ["u"])):
        blocks.append(_matrix_table(f"Variable machine: {name}", np.asarray(m), r, cl,
                                    f"ss.variable.{name}"))
    return blocks


def _valve_figure(scn: Scenario) -> Fig:
    valve = scn.variable.valve
    theta = np.linspace(0.0, valve.max_deg, 181)
    fig, axes = figures.new_figure(ncols=2, width=8.0, height=3.2)
    axes[0][0].plot(theta, open_area_fraction(theta, valve.closed_deg))
    axes[0][0].set_xlabel("valve angle (deg)")
    axes[0][0].set_ylabel("open area fraction a")
    axes[0][1].semilogy(theta, damping_lb_s_in(theta, valve))
    for th in scn.variable_grid.valve_deg:
        axes[0][1].plot([th], [float(damping_lb_s_in(th, valve))], "o", color="tab:red", ms=4)
    axes[0][1].set_xlabel("valve angle (deg)")
    axes[0][1].set_ylabel("damping C (lb-s/in)")
    for ax in axes[0]:
        ax.axvline(valve.closed_deg, color="0.5", ls=":", lw=1)
        ax.grid(True, alpha=0.3)
    fig.suptitle("Valve law (dots: the tested angles)", fontsize=10)
    return figure(fig, "Valve: open area and damping coefficient against spool angle "
                       f"(closes at {fmt(valve.closed_deg, 'valve_deg')} deg).")


def model_section(scn: Scenario) -> Section:
    sec = Section("models", "Machines and models", sources=["shakerctl.model (scenario, "
                                                             "linear.statespace, valve)"])
    const, var = _param_rows(scn)
    sec.add(Para(scn.notes) if scn.notes else Para("(no notes in the scenario)", "note"))
    sec.add(Fig(figures.svg_data_uri(figures.schematic_svg("constant")),
                "Constant-stroke machine (Kramer (1967) Fig. 11): housing and boom joined by "
                "the crank, the beam spring to ground.", "schematic of the constant machine"),
            Fig(figures.svg_data_uri(figures.schematic_svg("variable")),
                "Variable-stroke machine (Fig. 14): the cylinder-valve dashpot C between "
                "slide and piston rod.", "schematic of the variable machine"))
    sec.add(table("Constant-stroke machine parameters", ["symbol", "parameter", "value",
                                                         "unit"], const, key="params.constant"),
            table("Variable-stroke machine parameters", ["symbol", "parameter", "value",
                                                         "unit"], var, key="params.variable"))
    m = scn.measurement
    sec.add(table("Measurement model", ["quantity", "value", "unit"], [
        ["stroke resolution (bolt-head gauge)", m.stroke_resolution_in, "in"],
        ["acceleration resolution (Visicorder chart)", m.accel_resolution_in_s2, "in/s^2"],
        ["acceleration recording low-pass", m.accel_lowpass_hz, "Hz"],
        ["low-pass damping ratio", m.accel_lowpass_damping_ratio, "-"],
    ], key="params.measurement"))
    sec.add(Pre(EQUATIONS, "Equations of motion and frequency response"))
    sec.add(*_statespace_blocks(scn))
    sec.add(_valve_figure(scn))
    return sec
