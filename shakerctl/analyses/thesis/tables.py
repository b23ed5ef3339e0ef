"""Thesis tables 4 and 7 (and the shared readers of the thesis CSV files).

Part of :mod:`shakerctl.analyses.thesis.compare` (which re-exports everything): Table 4 against the
constant machine's closed form, Kramer (1967) Eq. 3/8 and 4/9; Table 7 against a python-control
``forced_response`` simulation (:func:`shakerctl.solvers.timedomain.linear_response`) of
:func:`shakerctl.model.linear.statespace` run to steady state.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.errors import InputError
from shakerctl.model.linear import (
    accel_0p_in_s2,
    beam_acceleration,
    plant_frf,
    statespace,
    stroke_pp_in,
)
from shakerctl.model.machine import Configuration
from shakerctl.model.scenario import Scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers.timedomain import linear_response

PRINTED_HALF_WIDTH_IN = 0.005  #: strokes are printed to 2 decimals
THESIS_TOLERANCE_IN = 0.001  #: the thesis's trial-and-error stopping rule
K_VARIABLE = 68.0  #: the variable machine was tested at one beam spring constant only
F = NDArray[np.float64]


def read_table(path: Path, columns: tuple[str, ...]) -> dict[str, F]:
    """Numeric columns of a thesis CSV (blank -> NaN); InputError naming file/line/column."""
    try:
        rows = list(csv.DictReader(path.read_text(encoding="utf-8-sig").splitlines()))
    except FileNotFoundError:
        raise InputError("data file not found", path=str(path)) from None
    if not rows or any(c not in rows[0] for c in columns):
        missing = [c for c in columns if not rows or c not in rows[0]]
        raise InputError(f"missing column {missing[0]!r}", path=str(path), line=1)
    out: dict[str, list[float]] = {c: [] for c in columns}
    for n, row in enumerate(rows, start=2):
        for c in columns:
            t = (row[c] or "").strip()
            try:
                out[c].append(float(t) if t else np.nan)
            except ValueError:
                raise InputError(f"column {c!r}: not a number: {t!r}", path=str(path),
                                 line=n) from None
    return {c: np.asarray(v, dtype=float) for c, v in out.items()}


def data_path(sc: Scenario, key: str) -> Path:
    if key not in sc.data:
        raise InputError("the scenario names no data file for this comparison", path=str(sc.source),
                         key=f"data.{key}")
    return sc.data[key]


def bisect(fun: Any, lo: F, hi: F, iters: int = 80) -> F:
    """Vectorised bisection for a root of ``fun`` in ``[lo, hi]`` (NaN where no sign change)."""
    flo, fhi = fun(lo), fun(hi)
    ok = np.sign(flo) * np.sign(fhi) <= 0
    lo, hi = lo.copy(), hi.copy()
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        fm = fun(mid)
        left = np.sign(fm) == np.sign(flo)
        lo = np.where(left, mid, lo)
        flo = np.where(left, fm, flo)
        hi = np.where(left, hi, mid)
    return np.where(ok, 0.5 * (lo + hi), np.nan)


def records(cols: dict[str, Any]) -> list[dict[str, Any]]:
    n = len(next(iter(cols.values())))
    return [{k: (v[i].item() if hasattr(v[i], "item") else v[i]) for k, v in cols.items()}
            for i in range(n)]


# --------------------------------------------------------------------------- Table 4


@dataclass(frozen=True, eq=False)
class Table4Check:
    """Constant machine: this model against Table 4 (Kramer (1967) Eq. 3/8 and 4/9)."""

    freq_cpm: F
    spring_lb_in: F
    added_weight_lb: F
    stroke_thesis_pp_in: F
    stroke_model_pp_in: F
    accel_thesis_0p_in_s2: F
    accel_model_0p_in_s2: F

    @property
    def stroke_residual_in(self) -> F:
        """Residual, thesis minus model (the printed stroke is the reference)."""
        return self.stroke_thesis_pp_in - self.stroke_model_pp_in

    @property
    def accel_rel_residual(self) -> F:
        """Relative residual, ``(thesis - model) / thesis``."""
        return 1.0 - self.accel_model_0p_in_s2 / self.accel_thesis_0p_in_s2

    @property
    def worst_stroke_error_in(self) -> float:
        return float(np.max(np.abs(self.stroke_residual_in)))

    @property
    def worst_accel_rel_error(self) -> float:
        return float(np.max(np.abs(self.accel_rel_residual)))

    def summary(self) -> dict[str, Any]:
        return {
            "table": "Table 4", "points": len(self.freq_cpm),
            "worst_stroke_error_in": self.worst_stroke_error_in,
            "worst_accel_rel_error": self.worst_accel_rel_error,
            "rows": records({
                "freq_cpm": self.freq_cpm, "spring_lb_in": self.spring_lb_in,
                "added_weight_lb": self.added_weight_lb,
                "stroke_thesis_pp_in": self.stroke_thesis_pp_in,
                "stroke_model_pp_in": self.stroke_model_pp_in,
                "stroke_residual_in": self.stroke_residual_in,
                "accel_thesis_0p_in_s2": self.accel_thesis_0p_in_s2,
                "accel_model_0p_in_s2": self.accel_model_0p_in_s2,
                "accel_rel_residual": self.accel_rel_residual}),
        }


def check_table4(sc: Scenario) -> Table4Check:
    """Evaluate the scenario's constant machine at every Table 4 point."""
    t = read_table(data_path(sc, "theory_constant"),
                    ("freq_cpm", "spring_lb_in", "added_weight_lb", "stroke_pp_in",
                     "accel_0p_in_s2"))
    stroke = np.empty_like(t["freq_cpm"])
    accel = np.empty_like(stroke)
    for i, (f, k, w) in enumerate(zip(t["freq_cpm"], t["spring_lb_in"], t["added_weight_lb"],
                                      strict=True)):
        p = sc.constant.plant(float(k), float(w))
        om = cpm_to_rad_s(f)
        h = plant_frf(p, om)
        stroke[i] = stroke_pp_in(h, p.crank_throw_in)
        accel[i] = accel_0p_in_s2(h, om, p.crank_throw_in)
    return Table4Check(t["freq_cpm"], t["spring_lb_in"], t["added_weight_lb"],
                       t["stroke_pp_in"], stroke, t["accel_0p_in_s2"], accel)


# --------------------------------------------------------------------------- Table 7


@dataclass(frozen=True, eq=False)
class Table7Check:
    """Table 7: time-domain simulation (python-control) vs the printed values and the FRF."""

    freq_cpm: F
    added_weight_lb: F
    valve_deg: F
    damping_lb_s_in: F
    stroke_thesis_pp_in: F
    accel_thesis_0p_in_s2: F
    stroke_td_pp_in: F
    accel_td_0p_in_s2: F
    stroke_frf_pp_in: F
    accel_frf_0p_in_s2: F
    sim_time_s: F
    settle_change: F  #: relative change of the stroke between the last two simulated cycles

    @property
    def worst_stroke_vs_thesis_in(self) -> float:
        return float(np.max(np.abs(self.stroke_td_pp_in - self.stroke_thesis_pp_in)))

    @property
    def worst_stroke_td_vs_frf(self) -> float:
        return float(np.max(np.abs(self.stroke_td_pp_in / self.stroke_frf_pp_in - 1.0)))

    @property
    def worst_accel_td_vs_frf(self) -> float:
        return float(np.max(np.abs(self.accel_td_0p_in_s2 / self.accel_frf_0p_in_s2 - 1.0)))

    def summary(self) -> dict[str, Any]:
        return {
            "table": "Table 7", "points": len(self.freq_cpm),
            "worst_stroke_td_vs_thesis_in": self.worst_stroke_vs_thesis_in,
            "worst_stroke_td_vs_frf_rel": self.worst_stroke_td_vs_frf,
            "worst_accel_td_vs_frf_rel": self.worst_accel_td_vs_frf,
            "rows": records({
                "freq_cpm": self.freq_cpm, "added_weight_lb": self.added_weight_lb,
                "valve_deg": self.valve_deg, "damping_lb_s_in": self.damping_lb_s_in,
                "stroke_thesis_pp_in": self.stroke_thesis_pp_in,
                "stroke_td_pp_in": self.stroke_td_pp_in, "stroke_frf_pp_in": self.stroke_frf_pp_in,
                "accel_thesis_0p_in_s2": self.accel_thesis_0p_in_s2,
                "accel_td_0p_in_s2": self.accel_td_0p_in_s2,
                "accel_frf_0p_in_s2": self.accel_frf_0p_in_s2,
                "sim_time_s": self.sim_time_s, "settle_change": self.settle_change}),
        }


def simulate_steady_state(plant: Configuration, freq_cpm: float, damping: float,
                          samples_per_cycle: int = 400,
                          decay: float = 1e-8) -> tuple[float, float, float, float]:
    """Simulate ``u = R sin(wt)`` from rest to steady state
    (:func:`shakerctl.solvers.timedomain.linear_response`, ``control.forced_response``).

    The run lasts until the slowest mode has decayed by ``decay`` (from the eigenvalues of
    :func:`statespace`), rounded up to whole cycles, plus two cycles.  Returns
    ``(stroke_pp_in, accel_0p_in_s2, sim_time_s, settle_change)`` measured over the last
    cycle (acceleration from :func:`beam_acceleration`, the equations of motion).
    """
    sys = statespace(plant, damping)
    sigma = float(np.min(-np.real(np.linalg.eigvals(sys.A))))
    om = float(cpm_to_rad_s(freq_cpm))
    period = 2 * np.pi / om
    n_cyc = int(np.ceil(np.log(1.0 / decay) / sigma / period)) + 2
    t = np.linspace(0.0, n_cyc * period, n_cyc * samples_per_cycle + 1)
    r = plant.crank_throw_in
    u = r * np.sin(om * t)
    resp = linear_response(sys, t, u)
    x_beam = resp.x_beam_in
    acc = beam_acceleration(plant, resp.states, u, r * om * np.cos(om * t),
                            -r * om**2 * np.sin(om * t), damping)
    last = slice(-samples_per_cycle - 1, None)
    prev = slice(-2 * samples_per_cycle - 1, -samples_per_cycle)
    stroke = float(np.ptp(x_beam[last]))
    change = abs(float(np.ptp(x_beam[prev])) / stroke - 1.0)
    return stroke, float(np.max(np.abs(acc[last]))), float(t[-1]), change


def check_table7(sc: Scenario, samples_per_cycle: int = 400) -> Table7Check:
    """Simulate every Table 7 point with its Table 5-6 coefficient."""
    t7 = read_table(data_path(sc, "theory_variable"),
                     ("freq_cpm", "added_weight_lb", "valve_deg", "stroke_pp_in",
                      "accel_0p_in_s2"))
    d = read_table(data_path(sc, "damping"),
                    ("freq_cpm", "added_weight_lb", "valve_deg", "damping_lb_s_in"))
    n = len(t7["freq_cpm"])
    out = {k: np.full(n, np.nan) for k in ("c", "s", "a", "sf", "af", "T", "ch")}
    for i in range(n):
        f, w, a = t7["freq_cpm"][i], t7["added_weight_lb"][i], t7["valve_deg"][i]
        hit = (d["freq_cpm"] == f) & (d["added_weight_lb"] == w) & (d["valve_deg"] == a)
        if not np.any(hit):
            raise InputError(f"Table 7 point {f:g} cpm / {w:g} lb / {a:g} deg has no Table 5-6 "
                             "coefficient", path=str(data_path(sc, "theory_variable")), line=i + 2)
        c = float(d["damping_lb_s_in"][hit][0])
        plant = sc.variable.plant(K_VARIABLE, float(w))
        om = cpm_to_rad_s(f)
        h = plant_frf(plant, om, c)
        out["c"][i] = c
        out["sf"][i] = stroke_pp_in(h, plant.crank_throw_in)
        out["af"][i] = accel_0p_in_s2(h, om, plant.crank_throw_in)
        out["s"][i], out["a"][i], out["T"][i], out["ch"][i] = simulate_steady_state(
            plant, float(f), c, samples_per_cycle)
    return Table7Check(t7["freq_cpm"], t7["added_weight_lb"], t7["valve_deg"], out["c"],
                       t7["stroke_pp_in"], t7["accel_0p_in_s2"], out["s"], out["a"], out["sf"],
                       out["af"], out["T"], out["ch"])


