"""Thesis Tables 5-6: the printed damping coefficients against the inverse of the measured strokes.

Read by :mod:`shakerctl.analyses.thesis.compare`. Kramer (1967) fitted C per test point by
trial and error on Eq. 10 (stopping within 0.001 in of the test stroke); here the inverse is
exact (:func:`shakerctl.analyses.inverse.solve_damping`), the printed precision of the strokes
(+/- 0.005 in) and the 1/32 in gauge resolution are carried along, and the disagreement at
408-535 cpm is measured and explained (:attr:`DampingCheck.finding`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.inverse import damping_band, solve_damping, stroke_vs_damping
from shakerctl.analyses.measured import load_measured, machine_valves
from shakerctl.analyses.thesis.tables import (
    K_VARIABLE,
    PRINTED_HALF_WIDTH_IN,
    THESIS_TOLERANCE_IN,
    F,
    bisect,
    data_path,
    read_table,
    records,
)
from shakerctl.model.machine import Configuration
from shakerctl.model.params import added_mass_lb_s2_in
from shakerctl.model.scenario import Scenario

# --------------------------------------------------------------------------- Tables 5-6


@dataclass(frozen=True, eq=False)
class DampingCheck:
    """Tables 5-6: printed coefficients vs the inverse applied to the measured strokes.

    Per point (NaN where the measured stroke did not survive, i.e. Table 2):
    ``stroke_from_printed_pp_in`` is this model's stroke with the printed C at the nominal
    frequency; ``residual_in`` the measured stroke minus that; ``damping_band`` the range
    of C consistent with the measured stroke's printed precision (+/- 0.005 in);
    ``apparent_freq_cpm`` the frequency at which the printed C reproduces the measured
    stroke (``apparent_freq_band`` for +/- 0.005 in).
    """

    freq_cpm: F
    added_weight_lb: F
    valve_deg: F
    damping_thesis_lb_s_in: F
    stroke_measured_pp_in: F
    stroke_from_printed_pp_in: F
    damping_inverse_lb_s_in: F
    inverse_status: NDArray[np.str_]
    damping_band_lo: F
    damping_band_hi: F
    apparent_freq_cpm: F
    apparent_freq_lo: F
    apparent_freq_hi: F
    factor_m1: F
    factor_m3: F
    factor_k: F
    mass_rounding_in: F  #: largest stroke change from rounding M1, M2, M3 to 3 decimals
    resolution_in: float
    explanations: tuple[str, ...]
    groups: tuple[dict[str, Any], ...]
    finding: str

    @property
    def has_measured(self) -> NDArray[np.bool_]:
        return np.asarray(np.isfinite(self.stroke_measured_pp_in))

    @property
    def residual_in(self) -> F:
        """Residual, measured minus the stroke the printed C gives."""
        return self.stroke_measured_pp_in - self.stroke_from_printed_pp_in

    @property
    def damping_rel_deviation(self) -> F:
        """``C_inverse / C_printed - 1``."""
        return self.damping_inverse_lb_s_in / self.damping_thesis_lb_s_in - 1.0

    @property
    def consistent_printed(self) -> NDArray[np.bool_]:
        """Printed C inside the band the stroke's printed precision allows."""
        c = self.damping_thesis_lb_s_in
        return np.asarray((c >= self.damping_band_lo) & (c <= self.damping_band_hi))

    @property
    def consistent_resolution(self) -> NDArray[np.bool_]:
        """Deviation within half the gauge resolution (1/64 in)."""
        return np.asarray(np.abs(self.residual_in) <= 0.5 * self.resolution_in)

    @property
    def worst_damping_rel_deviation(self) -> float:
        return float(np.nanmax(np.abs(self.damping_rel_deviation)))

    @property
    def worst_deviation_in(self) -> float:
        return float(np.nanmax(np.abs(self.residual_in)))

    def summary(self) -> dict[str, Any]:
        m = self.has_measured
        return {
            "table": "Tables 5-6", "points": len(self.freq_cpm),
            "points_with_measured_stroke": int(np.count_nonzero(m)),
            "worst_damping_rel_deviation": self.worst_damping_rel_deviation,
            "worst_stroke_deviation_in": self.worst_deviation_in,
            "inconsistent_with_printed_precision": int(np.count_nonzero(
                m & ~self.consistent_printed)),
            "inconsistent_with_gauge_resolution": int(np.count_nonzero(
                m & ~self.consistent_resolution)),
            "finding": self.finding, "groups": list(self.groups),
            "rows": records({
                "freq_cpm": self.freq_cpm, "added_weight_lb": self.added_weight_lb,
                "valve_deg": self.valve_deg, "damping_thesis_lb_s_in": self.damping_thesis_lb_s_in,
                "stroke_measured_pp_in": self.stroke_measured_pp_in,
                "stroke_from_printed_pp_in": self.stroke_from_printed_pp_in,
                "residual_in": self.residual_in,
                "residual_32nds": self.residual_in / self.resolution_in,
                "damping_inverse_lb_s_in": self.damping_inverse_lb_s_in,
                "damping_rel_deviation": self.damping_rel_deviation,
                "inverse_status": self.inverse_status,
                "damping_band_lo": self.damping_band_lo, "damping_band_hi": self.damping_band_hi,
                "consistent_printed": self.consistent_printed & m,
                "consistent_resolution": self.consistent_resolution & m,
                "apparent_freq_cpm": self.apparent_freq_cpm,
                "apparent_freq_lo": self.apparent_freq_lo,
                "apparent_freq_hi": self.apparent_freq_hi,
                "factor_m1": self.factor_m1, "factor_m3": self.factor_m3,
                "factor_k": self.factor_k, "mass_rounding_in": self.mass_rounding_in,
                "explanation": list(self.explanations)}),
        }


def _with_masses(plant: Configuration, change: Mapping[str, Callable[[float], float]]
                 ) -> Configuration:
    """``plant`` with the masses of the named bodies changed, each as a function of its whole
    mass (the blocks it carries included, as the thesis's M3 includes the added weight)."""
    blocks = added_mass_lb_s2_in(plant.added_weight_lb)
    bodies = []
    for b in plant.network.bodies:
        if b.name in change:
            own = blocks if b.carries_added_weight else 0.0
            b = replace(b, mass_lb_s2_in=change[b.name](b.mass_lb_s2_in + own) - own)
        bodies.append(b)
    return plant.with_network(replace(plant.network, bodies=tuple(bodies)))


def _scaled(plant: Configuration, name: str, v: float) -> Configuration:
    """``plant`` with M1 (the body the crank drives from), M3 (the beam's body, with its
    blocks) or the beam spring K scaled by ``v``."""
    if name == "k":
        return replace(plant, k=plant.k * v)
    body = plant.network.crank.a if name == "m1" else plant.network.beam
    return _with_masses(plant, {body: lambda m: m * v})


def _factor(plant: Configuration, f: float, c: float, target: float, name: str) -> float:
    """Scale of one plant parameter in ``[0.5, 2]`` that makes the printed C reproduce the
    measured stroke (Brent's method to 1e-15; NaN without a sign change there)."""
    from scipy.optimize import brentq

    def fun(v: float) -> float:
        return float(stroke_vs_damping(_scaled(plant, name, v), f, c)[()]) - target

    lo, hi = fun(0.5), fun(2.0)
    if np.sign(lo) * np.sign(hi) > 0 or not (np.isfinite(lo) and np.isfinite(hi)):
        return float("nan")
    return float(brentq(fun, 0.5, 2.0, xtol=1e-15, rtol=1e-15))


def check_damping(sc: Scenario) -> DampingCheck:
    """Tables 5-6 against the inverse of the measured strokes (see :class:`DampingCheck`)."""
    d = read_table(data_path(sc, "damping"),
                    ("freq_cpm", "added_weight_lb", "valve_deg", "damping_lb_s_in"))
    meas = load_measured(data_path(sc, "measured"), machines=machine_valves(sc))
    var = meas["variable"] if "variable" in meas else None
    n = len(d["freq_cpm"])
    s_meas = np.full(n, np.nan)
    for i in range(n):
        if var is None:
            break
        hit = ((var.freq_cpm == d["freq_cpm"][i]) & (var.added_weight_lb == d["added_weight_lb"][i])
               & (var.valve_deg == d["valve_deg"][i]) & (var.spring_lb_in == K_VARIABLE))
        if np.any(hit):
            s_meas[i] = var.stroke_pp_in[hit][0]
    res = sc.measurement.stroke_resolution_in
    cols: dict[str, F] = {k: np.full(n, np.nan) for k in
                          ("s_print", "c_inv", "b_lo", "b_hi", "fa", "fa_lo", "fa_hi",
                           "m1", "m3", "k", "mr")}
    status = np.full(n, "no_measurement", dtype="<U24")
    for w in np.unique(d["added_weight_lb"]):
        plant = sc.variable.plant(K_VARIABLE, float(w))
        sel = d["added_weight_lb"] == w
        f, c = d["freq_cpm"][sel], d["damping_lb_s_in"][sel]
        cols["s_print"][sel] = stroke_vs_damping(plant, f, c)
        sm = s_meas[sel]
        ok = np.isfinite(sm)
        idx = np.flatnonzero(sel)[ok]
        if not np.any(ok):
            continue
        inv = solve_damping(plant, f[ok], sm[ok])
        cols["c_inv"][idx] = inv.damping_lb_s_in
        status[idx] = inv.status
        lo, hi = damping_band(plant, f[ok], sm[ok], PRINTED_HALF_WIDTH_IN)
        cols["b_lo"][idx], cols["b_hi"][idx] = lo, hi
        for key, target in (("fa", sm[ok]), ("fa_lo", sm[ok] + PRINTED_HALF_WIDTH_IN),
                            ("fa_hi", sm[ok] - PRINTED_HALF_WIDTH_IN)):
            cols[key][idx] = bisect(
                lambda x, t=target, cc=c[ok], p=plant: stroke_vs_damping(p, x, cc) - t,
                0.75 * f[ok], 1.25 * f[ok])
        crank, beam = plant.network.crank, plant.network.beam
        corners = [_with_masses(plant, {crank.a: lambda m, a=a: m + a * 5e-4,
                                        crank.b: lambda m, b=b: m + b * 5e-4,
                                        beam: lambda m, g=g: m + g * 5e-4})
                   for a in (-1, 1) for b in (-1, 1) for g in (-1, 1)]
        base = cols["s_print"][idx]
        cols["mr"][idx] = np.max([np.abs(stroke_vs_damping(q, f[ok], c[ok]) - base)
                                  for q in corners], axis=0)
        for j, ii in enumerate(idx):
            for name, key in (("m1", "m1"), ("m3", "m3"), ("k", "k")):
                cols[key][ii] = _factor(plant, float(f[ok][j]), float(c[ok][j]),
                                        float(sm[ok][j]), name)
    resid = s_meas - cols["s_print"]  # measured - model, as every residual
    explanations = []
    for i in range(n):
        fi, wi, ai, ci = (d["freq_cpm"][i], d["added_weight_lb"][i], d["valve_deg"][i],
                          d["damping_lb_s_in"][i])
        head = f"{fi:g} cpm, {wi:g} lb, {ai:g} deg, C = {ci:.3f}: "
        if not np.isfinite(s_meas[i]):
            explanations.append(head + f"no measured stroke survives (Table 2 is missing); the "
                                f"printed C implies {cols['s_print'][i]:.3f} in at {fi:g} cpm, a "
                                "reconstruction, not a measurement")
            continue
        within = abs(resid[i]) <= PRINTED_HALF_WIDTH_IN
        txt = (f"printed C gives {cols['s_print'][i]:.4f} in vs measured {s_meas[i]:.2f} in "
               f"(measured - printed C: {resid[i]:+.4f} in, {resid[i] / s_meas[i]:+.1%}; "
               f"{resid[i] / res:+.2f} x 1/32 in)")
        if within:
            txt += "; consistent with the printed precision (+/- 0.005 in)"
            if abs(resid[i]) <= THESIS_TOLERANCE_IN:
                txt += " and within the thesis's 0.001 in tolerance"
            elif abs(resid[i]) <= THESIS_TOLERANCE_IN + cols["mr"][i]:
                txt += (" and within the thesis's 0.001 in tolerance once the 3-decimal "
                        f"printed masses are allowed for (worth up to {cols['mr'][i]:.4f} in)")
        else:
            txt += (f"; beyond the printed precision: the stroke needs C in "
                    f"[{cols['b_lo'][i]:.3f}, {cols['b_hi'][i]:.3f}] (inverse "
                    f"{cols['c_inv'][i]:.3f}, {cols['c_inv'][i] / ci - 1:+.1%}); the printed C "
                    f"reproduces the measured stroke at {cols['fa'][i]:.1f} cpm "
                    f"({cols['fa'][i] / fi - 1:+.1%}; band {cols['fa_lo'][i]:.1f}-"
                    f"{cols['fa_hi'][i]:.1f} cpm)"
                    + ("; still within half the 1/32 in gauge resolution"
                       if abs(resid[i]) <= 0.5 * res else
                       "; more than half the 1/32 in gauge resolution"))
        explanations.append(head + txt)
    groups = []
    for f0, w0 in sorted({(float(a), float(b)) for a, b in
                          zip(d["freq_cpm"], d["added_weight_lb"], strict=True)}):
        g = (d["freq_cpm"] == f0) & (d["added_weight_lb"] == w0) & np.isfinite(s_meas)
        if not np.any(g):
            continue
        g_lo, g_hi = float(np.max(cols["fa_lo"][g])), float(np.min(cols["fa_hi"][g]))
        groups.append({
            "freq_cpm": f0, "added_weight_lb": w0, "points": int(np.count_nonzero(g)),
            "mean_rel_residual": float(np.mean(resid[g] / s_meas[g])),
            "apparent_freq_min": float(np.min(cols["fa"][g])),
            "apparent_freq_max": float(np.max(cols["fa"][g])),
            "common_freq_lo": g_lo, "common_freq_hi": g_hi, "common_freq_exists": g_lo <= g_hi,
            "nominal_in_common_band": g_lo <= f0 <= g_hi})
    finding = _finding(groups, d["freq_cpm"], resid, s_meas, cols, res,
                       _table7_evidence(sc, d, cols))
    return DampingCheck(
        d["freq_cpm"], d["added_weight_lb"], d["valve_deg"], d["damping_lb_s_in"], s_meas,
        cols["s_print"], cols["c_inv"], status, cols["b_lo"], cols["b_hi"], cols["fa"],
        cols["fa_lo"], cols["fa_hi"], cols["m1"], cols["m3"], cols["k"], cols["mr"], res,
        tuple(explanations), tuple(groups), finding)


def _table7_evidence(sc: Scenario, d: dict[str, F], cols: dict[str, F]) -> str:
    """Table 7 above the lowest frequency: printed vs this model at the nominal and at the
    apparent frequency (where the printed C fits the measured stroke)."""
    if "theory_variable" not in sc.data:
        return ""
    t7 = read_table(data_path(sc, "theory_variable"),
                    ("freq_cpm", "added_weight_lb", "valve_deg", "stroke_pp_in"))
    items: list[str] = []
    short_nom: list[float] = []
    short_app: list[float] = []
    for f, w, a, s7 in zip(t7["freq_cpm"], t7["added_weight_lb"], t7["valve_deg"],
                           t7["stroke_pp_in"], strict=True):
        hit = np.flatnonzero((d["freq_cpm"] == f) & (d["added_weight_lb"] == w)
                             & (d["valve_deg"] == a))
        if f == np.min(d["freq_cpm"]) or hit.size == 0 or not np.isfinite(cols["fa"][hit[0]]):
            continue
        i = hit[0]
        plant = sc.variable.plant(K_VARIABLE, float(w))
        c = float(d["damping_lb_s_in"][i])
        s_nom = float(stroke_vs_damping(plant, f, c))
        s_app = float(stroke_vs_damping(plant, cols["fa"][i], c))
        short_nom.append(s_nom - s7)
        short_app.append(s_app - s7)
        items.append(f"{f:g} cpm/{w:g} lb/{a:g} deg: printed {s7:.2f} in, this model "
                     f"{s_nom:.3f} in at {f:g} cpm ({s7 - s_nom:+.3f}) and {s_app:.3f} in at "
                     f"{cols['fa'][i]:.1f} cpm ({s7 - s_app:+.3f})")
    if not items:
        return ""
    verdict = (" Its shortfall is the usual one at the nominal speed "
               f"({min(short_nom):.3f}-{max(short_nom):.3f} in) and larger at the apparent one "
               f"({min(short_app):.3f}-{max(short_app):.3f} in), so the integration most likely "
               "ran at the nominal speed." if max(short_nom) <= 0.021 < max(short_app) else "")
    return ("Table 7 (the thesis's own integration, which runs about 0.02 in below the exact "
            "steady state at 325 cpm): " + "; ".join(items) + "." + verdict)


def _finding(groups: list[dict[str, Any]], freq: F, resid: F, s_meas: F, cols: dict[str, F],
             res: float, t7_evidence: str = "") -> str:
    """The Tables 5-6 discrepancy in words, with this run's numbers (``resid``: measured minus
    the stroke of the printed C)."""
    m = np.isfinite(s_meas)
    low = m & (freq == np.min(freq))
    high = m & ~low
    rel = resid / s_meas
    parts = [
        f"At {np.min(freq):g} cpm the printed coefficients reproduce the measured strokes "
        f"within {np.max(np.abs(resid[low])):.4f} in (the thesis's stopping tolerance is 0.001 in; "
        f"rounding the printed masses to 3 decimals is worth {np.min(cols['mr'][low]):.4f}-"
        f"{np.max(cols['mr'][low]):.4f} in at these points). At {np.min(freq[high]):g}-"
        f"{np.max(freq[high]):g} cpm they give strokes {np.min(rel[high]):.1%} to "
        f"{np.max(rel[high]):.1%} low"
        + (", every one of them low, never high: a systematic bias, not reading noise."
           if np.all(resid[high] > 0) else ".")]
    gtxt = []
    for g in groups:
        if g["freq_cpm"] == np.min(freq):
            continue
        band = (f"{g['common_freq_lo']:.1f}-{g['common_freq_hi']:.1f} cpm"
                if g["common_freq_exists"] else "no common frequency")
        gtxt.append(f"{g['freq_cpm']:g} cpm/{g['added_weight_lb']:g} lb: "
                    f"{g['apparent_freq_min']:.1f}-{g['apparent_freq_max']:.1f} cpm "
                    f"(common band {band}"
                    + (", includes nominal)" if g["nominal_in_common_band"] else ")"))
    parts.append("The printed coefficients would reproduce the measured strokes if the "
                 "thesis's Eq. 10 program had run at a lower frequency: " + "; ".join(gtxt) + ".")
    parts.append(
        "Within a group the apparent frequency creeps up with C, so it is not a frequency "
        "exactly, but one frequency per group fits every point to the strokes' printed "
        "precision (+/- 0.005 in) wherever a common band exists; at 498 and 535 cpm the "
        "strokes are so small that the band includes the nominal frequency.")
    parts.append(
        "No single parameter error explains it: the factor on M1 that would make the printed "
        f"coefficients fit ranges {np.nanmin(cols['m1'][m]):.3f}-{np.nanmax(cols['m1'][m]):.3f}, "
        f"on M3 {np.nanmin(cols['m3'][m]):.3f}-{np.nanmax(cols['m3'][m]):.3f}, on K "
        f"{np.nanmin(cols['k'][m]):.2f}-{np.nanmax(cols['k'][m]):.2f}, against 1.00 at "
        f"{np.min(freq):g} cpm.")
    if t7_evidence:
        parts.append(t7_evidence)
    parts.append(
        "The mismatch therefore sits in the Eq. 10 fitting program's inputs, most likely the "
        "crank speed: "
        "either a slip in what that program was given, or the tests at 408-535 cpm really ran "
        "some 2-5 % below the speeds the tables print (the tractor engine set the speed) and "
        "the program used the actual speeds. The data cannot tell these apart.")
    n_res = int(np.count_nonzero(m & (np.abs(resid) > 0.5 * res)))
    parts.append(
        f"Against the 1/32 in gauge resolution the largest deviation is "
        f"{np.max(np.abs(resid[m])) / res:.2f} x 1/32 in; {n_res} of {int(np.count_nonzero(m))} "
        "points deviate by more than half a division (1/64 in), so the bias matters for the "
        "fitted coefficients (3-6 % in C) but hardly for the strokes.")
    return " ".join(parts)


