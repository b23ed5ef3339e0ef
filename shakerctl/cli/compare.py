"""``shakerctl compare``: the thesis reproduced, and measured vs this model vs the thesis's theory.

Thin: every number comes from :func:`shakerctl.analyses.thesis.compare.compare_thesis`. Every
table is described once (:class:`Block`: its title, caption and columns) and printed from that
one description three ways: a rich table on the terminal, CSV (``--csv``) or JSON (``--json``).
The rich tables are narrow enough for an 80-column terminal: each thesis table is printed as a
stroke block and an acceleration (or damping) block.

Residuals are measured minus model throughout; against a printed thesis table, whose numbers
are the reference there, thesis minus model.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from shakerctl.cli.common import JsonOpt, ScenarioOpt, echo_json, handle_input_errors
from shakerctl.errors import InputError
from shakerctl.io import dumps, jsonable, write_atomic

if TYPE_CHECKING:
    from shakerctl.analyses.thesis.compare import ThesisComparison

SECTIONS = ("all", "headline", "table4", "damping", "table7", "measured")

Row = dict[str, Any]


def _f(v: Any, spec: str = ".3f") -> str:
    """A number for the screen (``-`` for a missing value)."""
    if v is None or (isinstance(v, float) and v != v):
        return "-"
    return format(v, spec)


@dataclass(frozen=True)
class Col:
    """One column: screen header, the row key it shows, and its screen format.

    ``text`` (a row -> str) replaces the plain format where a cell is more than one number;
    ``screen=False`` leaves the column out of the terminal table (CSV and JSON keep it).
    """

    header: str
    key: str
    spec: str = ".3f"
    text: Callable[[Row], str] | None = None
    screen: bool = True

    def cell(self, row: Row) -> str:
        return self.text(row) if self.text is not None else _f(row.get(self.key), self.spec)


@dataclass(frozen=True)
class Block:
    """One table of ``compare``: its rows and how each output shows them."""

    name: str  #: stable id: the ``--json`` key and the ``--csv`` table name
    title: str
    caption: str
    cols: tuple[Col, ...]
    rows: tuple[Row, ...]

    def rich(self) -> Table:
        t = Table(title=self.title, caption=self.caption, box=box.SIMPLE_HEAD,
                  title_justify="left", caption_justify="left", pad_edge=False)
        cols = [c for c in self.cols if c.screen]
        for c in cols:
            left = c.spec == "s"
            t.add_column(c.header, justify="left" if left else "right", no_wrap=not left,
                         overflow="fold")
        for r in self.rows:
            t.add_row(*(c.cell(r) for c in cols))
        return t

    def records(self) -> list[Row]:
        """The rows with their full-precision values (one key per column)."""
        return [jsonable({c.key: r.get(c.key) for c in self.cols}) for r in self.rows]

    def csv(self) -> str:
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow([c.key for c in self.cols])
        for rec in self.records():
            wr.writerow(["" if rec[c.key] is None else rec[c.key] for c in self.cols])
        return buf.getvalue()

    def summary(self) -> dict[str, Any]:
        return {"name": self.name, "title": self.title, "caption": self.caption,
                "columns": [c.key for c in self.cols], "rows": self.records()}


CPM, K, W, VALVE = (Col("cpm", "freq_cpm", "g"), Col("K", "spring_lb_in", "g"),
                    Col("W", "added_weight_lb", "g"), Col("valve", "valve_deg", "g"))


def _headline(res: ThesisComparison) -> list[Block]:
    h = res.headline()
    spec = (("Table 4 stroke (in)", "table4_worst_stroke_error_in", ".4f", "0.01"),
            ("Table 4 acceleration", "table4_worst_accel_rel_error", ".3%", "0.5 %"),
            ("Tables 5-6 C, inverse vs printed", "tables56_worst_damping_rel_deviation",
             ".2%", "see finding"),
            ("Tables 5-6 stroke from printed C (in)", "tables56_worst_stroke_deviation_in",
             ".4f", "see finding"),
            ("Table 7 stroke, simulation vs printed (in)",
             "table7_worst_stroke_td_vs_thesis_in", ".4f", "0.03"),
            ("Table 7 stroke, simulation vs FRF", "table7_worst_stroke_td_vs_frf_rel",
             ".4%", "0.5 %"),
            ("Table 7 accel, simulation vs FRF", "table7_worst_accel_td_vs_frf_rel", ".4%",
             "0.5 %"))
    rows = tuple({"check": label, "key": key, "worst": h[key], "spec": fs, "tolerance": tol}
                 for label, key, fs, tol in spec)
    return [Block("headline", "Worst errors against the thesis's tables",
                  "worst: the largest absolute residual over the table's points",
                  (Col("check", "check", "s"), Col("quantity", "key", "s", screen=False),
                   Col("worst", "worst", text=lambda r: format(r["worst"], r["spec"])),
                   Col("tolerance", "tolerance", "s")), rows)]


def _table4(res: ThesisComparison) -> list[Block]:
    rows = tuple(res.table4.summary()["rows"])
    cap = "residual: thesis - model (the printed number is the reference)"
    return [
        Block("table4_stroke", "Table 4, constant machine: stroke (in, peak-to-peak)",
              cap + "; K lb/in, W lb added",
              (CPM, K, W, Col("thesis", "stroke_thesis_pp_in", ".2f"),
               Col("model", "stroke_model_pp_in", ".4f"),
               Col("residual", "stroke_residual_in", "+.4f")), rows),
        Block("table4_accel", "Table 4, constant machine: acceleration (in/s^2, zero-to-peak)",
              cap + ", relative to the thesis",
              (CPM, K, W, Col("thesis", "accel_thesis_0p_in_s2", ".0f"),
               Col("model", "accel_model_0p_in_s2", ".1f"),
               Col("residual", "accel_rel_residual", "+.2%")), rows)]


def _damping(res: ThesisComparison) -> list[Block]:
    rows = tuple(res.damping.summary()["rows"])

    def band(r: Row) -> str:
        lo, hi = r["damping_band_lo"], r["damping_band_hi"]
        return f"{_f(lo)}-{_f(hi)}" if lo == lo and lo is not None else "-"

    def resid(r: Row) -> str:
        text = _f(r["residual_in"], "+.4f")
        measured = r["stroke_measured_pp_in"]
        ok = r["consistent_printed"] or measured is None or measured != measured
        return text if ok else f"[red]{text}[/red]"

    return [
        Block("tables5_6_stroke", "Tables 5-6, variable machine: stroke (in, peak-to-peak) "
              "with the printed damping coefficient",
              "residual: measured - stroke from the printed C (red: beyond the measured "
              "stroke's printed precision, +/-0.005 in); W lb added, valve deg, C lb-s/in",
              (CPM, W, VALVE, Col("C printed", "damping_thesis_lb_s_in"),
               Col("measured", "stroke_measured_pp_in", ".2f"),
               Col("from C", "stroke_from_printed_pp_in", ".4f"),
               Col("residual", "residual_in", text=resid)), rows),
        Block("tables5_6_damping", "Tables 5-6, variable machine: damping coefficient "
              "(lb-s/in) from the measured stroke",
              "inverse: the C whose stroke is the measured one; band: C for the measured "
              "stroke +/-0.005 in; f apparent: the crank speed (cpm) at which the printed C "
              "gives the measured stroke",
              (CPM, W, VALVE, Col("printed", "damping_thesis_lb_s_in"),
               Col("inverse", "damping_inverse_lb_s_in"),
               Col("band", "damping_band_lo", text=band),
               Col("f apparent", "apparent_freq_cpm", ".1f")), rows)]


def _table7(res: ThesisComparison) -> list[Block]:
    rows = tuple(res.table7.summary()["rows"])
    cols = (CPM, W, VALVE, Col("C", "damping_lb_s_in"))
    cap = ("thesis: its 1 ms integration; simulation: python-control to steady state; FRF: "
           "this model's frequency response; W lb added, valve deg, C lb-s/in")
    return [
        Block("table7_stroke", "Table 7, variable machine: stroke (in, peak-to-peak)", cap,
              (*cols, Col("thesis", "stroke_thesis_pp_in", ".2f"),
               Col("simulation", "stroke_td_pp_in", ".4f"),
               Col("FRF", "stroke_frf_pp_in", ".4f")), rows),
        Block("table7_accel", "Table 7, variable machine: acceleration (in/s^2, zero-to-peak)",
              "sim (s): simulated time to steady state",
              (*cols, Col("thesis", "accel_thesis_0p_in_s2", ".0f"),
               Col("simulation", "accel_td_0p_in_s2", ".1f"),
               Col("FRF", "accel_frf_0p_in_s2", ".1f"), Col("sim (s)", "sim_time_s", ".1f")),
              rows)]


def _inverse(r: Row) -> str:
    if r.get("inverse_status") == "above_bound":
        return f"none: > {_f(r['stroke_bound_pp_in'])} in"
    return _f(r.get("damping_inverse_lb_s_in"))


def _at_valve_angle(r: Row) -> bool:
    v = r.get("valve_deg")
    return v is not None and math.isfinite(v)


def _measured(res: ThesisComparison) -> list[Block]:
    rows = res.measured.rows
    # rows at a valve angle are the valve machine's (NaN / None: no valve)
    const = tuple(r for r in rows if not _at_valve_angle(r))
    var = tuple(r for r in rows if _at_valve_angle(r))
    resid = "residual: measured - predicted"
    out: list[Block] = []
    if const:
        out += [
            Block("measured_constant_stroke", "Measured, constant machine: stroke "
                  "(in, peak-to-peak)",
                  f"{resid}; model: this project's closed form; thesis: Table 4; "
                  "K lb/in, W lb added",
                  (CPM, K, W, Col("measured", "stroke_measured_pp_in", ".2f"),
                   Col("model", "stroke_model_pp_in"),
                   Col("residual", "stroke_model_residual_in", "+.3f"),
                   Col("thesis", "stroke_thesis_pp_in", ".2f"),
                   Col("residual", "stroke_thesis_residual_in", "+.3f")), const),
            Block("measured_constant_accel", "Measured, constant machine: acceleration "
                  "(in/s^2, zero-to-peak)", f"{resid}, relative to the measured value",
                  (CPM, K, W, Col("measured", "accel_measured_0p_in_s2", ".0f"),
                   Col("model", "accel_model_0p_in_s2", ".0f"),
                   Col("residual", "accel_model_rel_residual", "+.1%"),
                   Col("thesis", "accel_thesis_0p_in_s2", ".0f"),
                   Col("residual", "accel_thesis_rel_residual", "+.1%")), const)]
    if var:
        spring = ", ".join(sorted({f"{r['spring_lb_in']:g}" for r in var}))
        out += [
            Block("measured_variable_stroke", "Measured, variable machine: stroke "
                  "(in, peak-to-peak)",
                  f"{resid}; model: with the printed Tables 5-6 coefficient; valve law: with "
                  f"the scenario's valve law C(angle); thesis: Table 7; K = {spring} lb/in, "
                  "W lb added, valve deg",
                  (CPM, W, VALVE, Col("measured", "stroke_measured_pp_in", ".2f"),
                   Col("model", "stroke_model_pp_in"),
                   Col("residual", "stroke_model_residual_in", "+.3f"),
                   Col("valve law", "stroke_valve_pp_in"),
                   Col("thesis", "stroke_thesis_pp_in", ".2f")), var),
            Block("measured_variable_accel", "Measured, variable machine: acceleration "
                  "(in/s^2, zero-to-peak), and the damping the measured stroke needs",
                  f"{resid}, relative to the measured value; C inverse (lb-s/in): the "
                  "viscous damping whose stroke is the measured one (none: the measured "
                  "stroke is above any viscous damper's)",
                  (CPM, W, VALVE, Col("measured", "accel_measured_0p_in_s2", ".0f"),
                   Col("model", "accel_model_0p_in_s2", ".0f"),
                   Col("residual", "accel_model_rel_residual", "+.1%"),
                   Col("thesis", "accel_thesis_0p_in_s2", ".0f"),
                   Col("C inverse", "damping_inverse_lb_s_in", text=_inverse)), var)]
    return out


def blocks(res: ThesisComparison, section: str = "all") -> list[Block]:
    """The tables of ``section`` (``all``: every one), in print order."""
    makers: dict[str, Callable[[ThesisComparison], list[Block]]] = {
        "headline": _headline, "table4": _table4, "damping": _damping, "table7": _table7,
        "measured": _measured}
    return [b for name, make in makers.items() if section in ("all", name) for b in make(res)]


def blocks_csv(tables: Sequence[Block]) -> str:
    """Every table as CSV, each after a ``# name: title`` line, tables apart by a blank line."""
    return "\n".join(f"# {b.name}: {b.title}\n{b.csv()}" for b in tables)


def measured_csv(res: ThesisComparison) -> str:
    """Every measured point as CSV (the columns of :class:`MeasuredComparison` rows)."""
    rows = [jsonable(r) for r in res.measured.rows]
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    wr = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    wr.writeheader()
    for r in rows:
        wr.writerow({k: "" if r.get(k) is None else r[k] for k in keys})
    return buf.getvalue()


@handle_input_errors
def compare(
    section: Annotated[str, typer.Option(
        "--section", help="What to print: all, headline, table4, damping, table7 or "
                          "measured.")] = "all",
    out: Annotated[Path | None, typer.Option(
        "--out", help="Directory for thesis_comparison.svg, measured_comparison.csv and "
                      "thesis_comparison.json.")] = None,
    json_out: JsonOpt = False,
    csv_out: Annotated[bool, typer.Option(
        "--csv", help="Print the section's tables as CSV (full precision; each table after "
                      "a '# name: title' line).")] = False,
    tables: Annotated[bool, typer.Option(
        "--tables", help="With --json: the printed tables (columns and rows) instead of the "
                         "whole comparison.")] = False,
    scenario: ScenarioOpt = None,
) -> None:
    """The thesis reproduced (Tables 4, 5-6, 7) and measured vs model vs thesis theory.

    Residuals are measured - model (thesis - model against a printed thesis table).
    """
    if section not in SECTIONS:
        raise InputError(f"--section: expected one of {', '.join(SECTIONS)}, got {section!r}")
    if json_out and csv_out:
        raise InputError("give either --json or --csv, not both")
    from shakerctl.io import check_out_dir, output_set

    if out is not None:
        check_out_dir(out)
    from shakerctl.cli.progress import steps

    written: list[Path] = []
    with steps("Loading the model libraries") as step:
        from shakerctl.analyses.sweep import save_figure
        from shakerctl.analyses.thesis.compare import compare_thesis

        res = compare_thesis(scenario, step=step)
        if out is not None:
            step(f"Writing the figure, CSV and JSON to {out}")
            names = ("thesis_comparison.svg", "measured_comparison.csv",
                     "thesis_comparison.json")
            with output_set(out) as stage:  # the figure, the CSV and the JSON, or none
                save_figure(res.plot(), stage / names[0])
                write_atomic(stage / names[1], measured_csv(res))
                write_atomic(stage / names[2], dumps(res.summary()) + "\n")
            written = [out / n for n in names]
    shown = blocks(res, section)
    if json_out:
        if tables:
            echo_json(dumps({b.name: b.summary() for b in shown}))
            return
        summ = res.summary()
        key = {"headline": "headline", "table4": "table4", "damping": "tables5_6",
               "table7": "table7", "measured": "measured"}.get(section)
        echo_json(dumps(summ if key is None else summ[key]))
        return
    if csv_out:
        typer.echo(blocks_csv(shown), nl=False)
        return
    console = Console(highlight=False)
    for b in shown:
        console.print(b.rich())
        if b.name == "tables5_6_damping":
            console.print("[bold]Finding (Tables 5-6):[/bold] " + res.damping.finding)
            console.print()
    for p in written:
        console.print(f"wrote {p}")
