"""``shakerctl compare``: the thesis reproduced, and measured vs this model vs the thesis's theory.

Thin: every number comes from :func:`shakerctl.analysis.thesis.compare_thesis`.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from shakerctl.analysis.sweep import save_figure
from shakerctl.analysis.thesis import ThesisComparison, compare_thesis
from shakerctl.cli.common import JsonOpt, ScenarioOpt, echo_json, handle_input_errors
from shakerctl.errors import InputError
from shakerctl.io import dumps, jsonable, write_atomic

SECTIONS = ("all", "table4", "damping", "table7", "measured")


def _f(v: Any, spec: str = ".3f") -> str:
    return "-" if v is None or (isinstance(v, float) and v != v) else format(v, spec)


def _headline(res: ThesisComparison) -> Table:
    t = Table(title="Worst errors against the thesis's tables")
    t.add_column("check")
    t.add_column("worst", justify="right")
    t.add_column("tolerance", justify="right")
    h = res.headline()
    for label, key, spec, tol in (
            ("Table 4 stroke (in)", "table4_worst_stroke_error_in", ".4f", "0.01"),
            ("Table 4 acceleration", "table4_worst_accel_rel_error", ".3%", "0.5 %"),
            ("Tables 5-6 C, inverse vs printed", "tables56_worst_damping_rel_deviation", ".2%",
             "see finding"),
            ("Tables 5-6 stroke from printed C (in)", "tables56_worst_stroke_deviation_in", ".4f",
             "see finding"),
            ("Table 7 stroke, simulation vs printed (in)", "table7_worst_stroke_td_vs_thesis_in",
             ".4f", "0.03"),
            ("Table 7 stroke, simulation vs FRF", "table7_worst_stroke_td_vs_frf_rel", ".4%",
             "0.5 %"),
            ("Table 7 accel, simulation vs FRF", "table7_worst_accel_td_vs_frf_rel", ".4%",
             "0.5 %")):
        t.add_row(label, format(h[key], spec), tol)
    return t


def _damping_table(res: ThesisComparison) -> Table:
    t = Table(title="Tables 5-6: printed coefficient vs the inverse of the measured stroke")
    for c in ("cpm", "W", "valve", "C printed", "stroke meas", "stroke(C printed)", "dev (in)",
              "C inverse", "C band (+/-0.005 in)", "f apparent"):
        t.add_column(c, justify="right")
    for r in res.damping.summary()["rows"]:
        band = (f"{_f(r['damping_band_lo'])}-{_f(r['damping_band_hi'])}"
                if r["damping_band_lo"] == r["damping_band_lo"] else "-")
        ok = r["consistent_printed"] or r["stroke_measured_pp_in"] != r["stroke_measured_pp_in"]
        dev = _f(r["deviation_in"], "+.4f")
        t.add_row(_f(r["freq_cpm"], "g"), _f(r["added_weight_lb"], "g"), _f(r["valve_deg"], "g"),
                  _f(r["damping_thesis_lb_s_in"]), _f(r["stroke_measured_pp_in"], ".2f"),
                  _f(r["stroke_from_printed_pp_in"], ".4f"), dev if ok else f"[red]{dev}[/red]",
                  _f(r["damping_inverse_lb_s_in"]), band, _f(r["apparent_freq_cpm"], ".1f"))
    return t


def _table7(res: ThesisComparison) -> Table:
    t = Table(title="Table 7: time-domain simulation (python-control) vs printed and FRF")
    for c in ("cpm", "W", "valve", "C", "stroke thesis", "stroke sim", "stroke FRF",
              "accel thesis", "accel sim", "accel FRF", "sim (s)"):
        t.add_column(c, justify="right")
    for r in res.table7.summary()["rows"]:
        t.add_row(_f(r["freq_cpm"], "g"), _f(r["added_weight_lb"], "g"), _f(r["valve_deg"], "g"),
                  _f(r["damping_lb_s_in"]), _f(r["stroke_thesis_pp_in"], ".2f"),
                  _f(r["stroke_td_pp_in"], ".4f"), _f(r["stroke_frf_pp_in"], ".4f"),
                  _f(r["accel_thesis_0p_in_s2"], ".0f"), _f(r["accel_td_0p_in_s2"], ".1f"),
                  _f(r["accel_frf_0p_in_s2"], ".1f"), _f(r["sim_time_s"], ".1f"))
    return t


def _table4(res: ThesisComparison) -> Table:
    t = Table(title="Table 4: constant machine, this model vs the thesis's closed form")
    for c in ("cpm", "K", "W", "stroke thesis", "stroke model", "err (in)", "accel thesis",
              "accel model", "err"):
        t.add_column(c, justify="right")
    for r in res.table4.summary()["rows"]:
        t.add_row(_f(r["freq_cpm"], "g"), _f(r["spring_lb_in"], "g"),
                  _f(r["added_weight_lb"], "g"), _f(r["stroke_thesis_pp_in"], ".2f"),
                  _f(r["stroke_model_pp_in"], ".4f"), _f(r["stroke_error_in"], "+.4f"),
                  _f(r["accel_thesis_0p_in_s2"], ".0f"), _f(r["accel_model_0p_in_s2"], ".1f"),
                  _f(r["accel_rel_error"], "+.2%"))
    return t


def _measured(res: ThesisComparison) -> Table:
    t = Table(title="Measured vs this model vs the thesis's theory (every measured point)")
    for c in ("machine", "cpm", "K", "W", "valve", "stroke meas", "model", "err", "thesis",
              "err", "valve law", "accel meas", "model", "thesis", "C inverse / note"):
        t.add_column(c, justify="right")
    for r in res.measured.rows:
        if r["machine"] == "variable":
            if r.get("inverse_status") == "above_bound":
                inv = f"none: > bound {_f(r['stroke_bound_pp_in'])}"
            else:
                inv = _f(r.get("damping_inverse_lb_s_in"))
        else:
            inv = ""
        t.add_row(r["machine"][:3], _f(r["freq_cpm"], "g"), _f(r["spring_lb_in"], "g"),
                  _f(r["added_weight_lb"], "g"), _f(r["valve_deg"], "g"),
                  _f(r["stroke_measured_pp_in"], ".2f"), _f(r["stroke_model_pp_in"], ".3f"),
                  _f(r["stroke_model_error_in"], "+.3f"), _f(r["stroke_thesis_pp_in"], ".2f"),
                  _f(r["stroke_thesis_error_in"], "+.3f"), _f(r.get("stroke_valve_pp_in")),
                  _f(r["accel_measured_0p_in_s2"], ".0f"),
                  _f(r["accel_model_0p_in_s2"], ".0f"), _f(r["accel_thesis_0p_in_s2"], ".0f"),
                  inv)
    t.caption = ("model: constant machine closed form; variable machine with the printed "
                 "Table 5-6 coefficient; valve law: with the scenario's valve law C(angle). "
                 "thesis: Table 4 (constant), Table 7 (variable). Units: in, in/s^2.")
    return t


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
        "--section", help="What to print: all, table4, damping, table7 or measured.")] = "all",
    out: Annotated[Path | None, typer.Option(
        "--out", help="Directory for thesis_comparison.svg, measured_comparison.csv and "
                      "thesis_comparison.json.")] = None,
    json_out: JsonOpt = False,
    scenario: ScenarioOpt = None,
) -> None:
    """The thesis reproduced (Tables 4, 5-6, 7) and measured vs model vs thesis theory."""
    if section not in SECTIONS:
        raise InputError(f"--section: expected one of {', '.join(SECTIONS)}, got {section!r}")
    res = compare_thesis(scenario)
    written: list[Path] = []
    if out is not None:
        written.append(save_figure(res.plot(), out / "thesis_comparison.svg"))
        written.append(write_atomic(out / "measured_comparison.csv", measured_csv(res)))
        written.append(write_atomic(out / "thesis_comparison.json", dumps(res.summary()) + "\n"))
    if json_out:
        summ = res.summary()
        key = {"table4": "table4", "damping": "tables5_6", "table7": "table7",
               "measured": "measured"}.get(section)
        echo_json(dumps(summ if key is None else summ[key]))
        return
    console = Console(highlight=False)
    console.print(_headline(res))
    if section in ("all", "table4"):
        console.print(_table4(res))
    if section in ("all", "damping"):
        console.print(_damping_table(res))
        console.print("[bold]Finding (Tables 5-6):[/bold] " + res.damping.finding)
    if section in ("all", "table7"):
        console.print(_table7(res))
    if section in ("all", "measured"):
        console.print(_measured(res))
    for p in written:
        console.print(f"wrote {p}")
