"""The report's building blocks and the machines-and-models section (from the model core).

A section is a list of blocks (paragraphs, tables, figures, preformatted equations); the
template renders them, escaping every piece of text.  Numbers are formatted by
:func:`shakerctl.report.numbers.fmt` (one format per quantity) and headers by
:func:`~shakerctl.report.numbers.label`; each header cell keeps its field name in
``data-field``, and tests compare report cells with ``fmt(value, field)`` of the CLI's JSON.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shakerctl.model.linear import statespace
from shakerctl.model.machine import Grid, NetworkMachine
from shakerctl.model.network import GROUND, Dashpot, Spring, StructuralDamping
from shakerctl.model.scenario import Scenario
from shakerctl.model.valve import damping_lb_s_in, open_area_fraction
from shakerctl.report import figures
from shakerctl.report.numbers import LABELS, fmt, label
from shakerctl.report.schematic import network_svg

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
    #: the section does not apply to the scenario (the thesis's own tables, for other machines)
    not_applicable: bool = False

    def add(self, *blocks: Block) -> Section:
        self.blocks.extend(blocks)
        return self

    def status(self) -> str:
        if self.not_applicable:
            return "not applicable"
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


def machine_rows(machine: NetworkMachine, grid: Grid) -> list[list[Any]]:
    """A machine's parameters from its network (symbol, parameter, value, unit): its bodies'
    masses, its elements, the crank throw, its test grid and its valve law."""
    def lst(xs: Sequence[float]) -> str:
        return ", ".join(fmt(x, "freq_cpm") for x in xs)

    rows: list[list[Any]] = []
    for b in machine.network.bodies:
        symbol, _, what = b.label.partition(", ") if ", " in b.label else (b.name, "", b.label)
        what = what or f"{b.name} mass"
        if b.carries_added_weight and "added weight" not in what:
            what += " (carries the added weight)"
        rows.append([symbol, what, b.mass_lb_s2_in, "lb-s^2/in"])
    rows.append(["R", "crank throw", machine.crank_throw_in, "in"])
    for e in machine.network.elements:
        ends = f"{e.a} to {e.b}"
        if isinstance(e, StructuralDamping):
            beam = machine.network.beam in (e.a, e.b) and GROUND in (e.a, e.b)
            rows.append(["zeta_b", "beam damping ratio", e.damping_ratio, "-"] if beam else
                        [e.name, f"structural damping ratio ({ends})", e.damping_ratio, "-"])
        elif isinstance(e, Spring) and e.stiffness_lb_in is not None:
            rows.append([e.name, f"spring ({ends})", e.stiffness_lb_in, "lb/in"])
        elif isinstance(e, Dashpot):
            rows.append([e.name, f"dashpot ({ends})", e.damping_lb_s_in, "lb-s/in"])
    rows += [["K", "beam spring constants tested", lst(grid.spring_lb_in), "lb/in"],
             ["W", "added weights tested", lst(grid.added_weight_lb), "lb"],
             ["f", "test frequencies", lst(grid.freq_cpm), "cpm"]]
    if machine.valve is not None:
        v = machine.valve
        rows += [["theta", "valve angles tested", lst(grid.valve_deg), "deg"],
                 ["d", "valve passage diameter", v.passage_diameter_in, "in"],
                 ["theta_c", "valve closing angle", v.closed_deg, "deg"],
                 ["c_floor", "open-valve damping", v.c_floor_lb_s_in, "lb-s/in"],
                 ["c_orifice", "orifice damping coefficient", v.c_orifice_lb_s_in, "lb-s/in"],
                 ["a_leak", "closed-valve leak area fraction", v.leak_area_frac, "-"],
                 ["n", "area exponent", v.area_exponent, "-"]]
    return rows


def _param_rows(scn: Scenario) -> tuple[list[list[Any]], list[list[Any]]]:
    return (machine_rows(scn.constant, scn.constant_grid),
            machine_rows(scn.variable, scn.variable_grid))


def _matrix_table(caption: str, m: np.ndarray, rows: Sequence[str], cols: Sequence[str],
                  key: str) -> Table:
    return table(caption, ["", *cols], [[r, *map(float, m[i])] for i, r in enumerate(rows)],
                 key=key)


def _ss_tables(label: str, key: str, sys: object) -> list[Block]:
    states = list(sys.state_labels)  # type: ignore[attr-defined]
    outs = list(sys.output_labels)  # type: ignore[attr-defined]
    return [_matrix_table(f"{label}: {name}", np.asarray(getattr(sys, name)), r, cl,
                          f"ss.{key}.{name}")
            for name, r, cl in (("A", states, states), ("B", states, ["u"]),
                                ("C", outs, states), ("D", outs, ["u"]))]


def _statespace_blocks(scn: Scenario) -> list[Block]:
    blocks: list[Block] = []
    k_c = scn.constant_grid.spring_lb_in[0]
    pc = scn.constant.plant(k_c, 0.0)
    blocks.append(Para(f"Constant machine, K = {fmt(k_c, 'spring_lb_in')} lb/in, no added "
                       "weight, derived from its network: states y_housing = (M1 x1 + M2 x2) "
                       "/ (M1 + M2), p_housing = (M1 + M2) y' + c_b x2; input u (in)."))
    blocks += _ss_tables("Constant machine", "constant", statespace(pc))
    k_v = scn.variable_grid.spring_lb_in[0]
    theta = 50.0 if 50.0 in scn.variable_grid.valve_deg else scn.variable_grid.valve_deg[0]
    cdamp = float(damping_lb_s_in(theta, scn.variable.valve_law))
    pv = scn.variable.plant(k_v, 0.0)
    blocks.append(Para(f"Variable machine, K = {fmt(k_v, 'spring_lb_in')} lb/in, no added "
                       f"weight, valve {fmt(theta, 'valve_deg')} deg (C = {fmt(cdamp)} lb-s/in "
                       "from the valve law), derived from its network: states z_housing = "
                       "M1 x1 + M2 x2 (the floating boom's mass-weighted displacement; its free "
                       "drift is not a state), y_rod = x3 (beam), p_rod = M3 x3' + c_b x3 - "
                       "C (x2 - x3); output x_cylinder = x3 - x2, the cylinder's extension."))
    blocks += _ss_tables("Variable machine", "variable", statespace(pv, cdamp))
    return blocks


def _valve_figure(scn: Scenario) -> Fig:
    valve = scn.variable.valve_law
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
    sec.add(Para(scn.notes) if scn.notes else Para("(no notes in the scenario)", "note"))
    if not scn.absent_thesis_machines:
        const, var = _param_rows(scn)
        sec.add(Fig(figures.svg_data_uri(network_svg(scn.constant.network)),
                    "Constant-stroke machine (Kramer (1967) Fig. 11), drawn from its network: "
                    "housing and boom joined by the crank, the beam spring to ground.",
                    "schematic of the constant machine"),
                Fig(figures.svg_data_uri(network_svg(scn.variable.network)),
                    "Variable-stroke machine (Fig. 14), drawn from its network: the "
                    "cylinder-valve dashpot C between slide and piston rod.",
                    "schematic of the variable machine"))
        sec.add(table("Constant-stroke machine parameters", ["symbol", "parameter", "value",
                                                             "unit"], const,
                      key="params.constant"),
                table("Variable-stroke machine parameters", ["symbol", "parameter", "value",
                                                             "unit"], var,
                      key="params.variable"))
    m = scn.measurement
    sec.add(table("Measurement model", ["quantity", "value", "unit"], [
        ["stroke resolution (bolt-head gauge)", m.stroke_resolution_in, "in"],
        ["acceleration resolution (Visicorder chart)", m.accel_resolution_in_s2, "in/s^2"],
        ["acceleration recording low-pass", m.accel_lowpass_hz, "Hz"],
        ["low-pass damping ratio", m.accel_lowpass_damping_ratio, "-"],
    ], key="params.measurement"))
    if not scn.absent_thesis_machines:
        sec.add(Pre(EQUATIONS, "Equations of motion and frequency response"))
        sec.add(*_statespace_blocks(scn))
        sec.add(_valve_figure(scn))
    for name, mach in scn.networks.items():
        sec.subsections.append(_network_model(name, mach, scn.grid(name)))
    return sec


def _network_model(name: str, mach: NetworkMachine, grid: Grid) -> Section:
    """A machine given as a network: its parameters and its state space at the first test
    configuration (the valve at its middle tested angle)."""
    sub = Section(f"models-{name}", f"Machine {name}")
    if mach.description:
        sub.add(Para(f"{name}: {mach.description}."))
    sub.add(Fig(figures.svg_data_uri(network_svg(mach.network)),
                f"Machine {name}, drawn from its network: its bodies, and its elements keyed "
                "to the legend.", f"schematic of machine {name}"))
    sub.add(table(f"Machine {name}: parameters", ["symbol", "parameter", "value", "unit"],
                  machine_rows(mach, grid), key=f"params.{name}"))
    k = grid.spring_lb_in[0]
    c = None
    words = ""
    if mach.valve is not None and grid.valve_deg:
        theta = sorted(grid.valve_deg)[len(grid.valve_deg) // 2]
        c = float(damping_lb_s_in(theta, mach.valve))
        words = (f", valve {fmt(theta, 'valve_deg')} deg (C = {fmt(c)} lb-s/in from the valve "
                 "law)")
    sub.add(Para(f"Machine {name}, K = {fmt(k, 'spring_lb_in')} lb/in, no added weight{words}, "
                 "derived from its network (states: see shakerctl.model.assembly.realise)."))
    sub.add(*_ss_tables(f"Machine {name}", name, statespace(mach.plant(k, 0.0), c)))
    return sub
