"""What the data can support before and after any fit: model-free checks, floors, verdicts.

Model-free checks (no model fitted):

* **acceleration over the sinusoid's bound.**  A periodic beam motion of peak-to-peak stroke
  ``s`` at crank speed ``w`` (period ``T = 2 pi / w``) whose acceleration stays within ``M``
  covers at most ``M T^2 / 16`` between its extremes (the bang-bang motion, ``+-M`` for a
  half period each, is the extreme case), so its peak acceleration is at least
  ``(8 / pi^2) w^2 s / 2`` (:data:`PERIODIC_MIN`): a pure sinusoid has ``w^2 s / 2``, and
  harmonics can lower the peak by up to ``1 - 8/pi^2 = 19 %``.  So ``r = a / (w^2 s / 2) >=
  8/pi^2`` for true readings.  A recording chain of gain ``g`` reads ``g`` times the true
  acceleration while the stroke gauge reads the stroke itself, so every point bounds the gain
  from above: ``g <= r pi^2 / 8``.  With the readings' errors (stroke resolution,
  acceleration reading error) the bound is ``min_i r_i (pi^2/8) exp(z sigma_i)``, ``z`` the
  family-wise one-sided 95 % quantile of the normal distribution over the ``n`` points
  (Bonferroni: ``Phi(z) = 1 - 0.05 / n``; the smallest of ``n`` noisy ratios is biased low,
  so a per-point tolerance would contradict a true gain at one point in two on 32 points);
  one accelerometer chain shared by two machines has the smaller of their bounds.
* **repeat consistency.**  Readings of the same physical condition: the same crank speed,
  beam spring and added weight, and a valve angle at or beyond the valve's closure (every
  closed setting is the same closed valve; Kramer (1967), the valve closes at about 65 deg).
  Their scatter is what no model of the machine can explain.

Floors: the stroke rms and the acceleration log-rms a model cannot go below: the reading
noise (the standard deviations the score uses, :func:`shakerctl.analyses.diagnose.fit.
make_problem`), and the pooled scatter of the repeated readings where there are any.

Verdict: a model explains a machine's readings when each reading kind's reduced chi-square
(residuals over the reading noise) is within the range the noise alone gives,
``chi2 / n <= 1 + 3 sqrt(2 / n)`` (the chi-square distribution's mean plus three standard
deviations, per reading), and no group of points (one crank speed, added weight, valve angle or
beam spring) is off on average by more than three standard errors; otherwise it is
unexplained, with the groups that carry the misfit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.diagnose.fit import Problem
from shakerctl.model.units import cpm_to_rad_s

Arr = NDArray[np.float64]
Z_GROUP = 3.0  #: a group's mean residual beyond this many standard errors carries misfit
#: the least ``a / (w^2 s / 2)`` of any periodic motion (the bang-bang acceleration's): see the
#: module docstring
PERIODIC_MIN = 8.0 / math.pi**2
FAMILY_ALPHA = 0.05  #: the family-wise error rate of the gain bound over a machine's points


def tolerance_sigmas(n_points: int) -> float:
    """The reading tolerance of the gain bound over ``n_points`` points, in standard
    deviations: the one-sided ``1 - FAMILY_ALPHA / n`` normal quantile (Bonferroni)."""
    from scipy.stats import norm

    return float(norm.isf(FAMILY_ALPHA / max(n_points, 1)))


def gain_bounds(prob: Problem) -> tuple[NDArray[np.bool_], Arr, Arr]:
    """Where both readings exist, ``r = a / (w^2 s / 2)`` there and the gain bound
    ``r (pi^2 / 8) exp(z sigma)`` of each point (see the module docstring)."""
    ok = prob.has_s & prob.has_a & (np.nan_to_num(prob.stroke) > 0)
    w = np.asarray(cpm_to_rad_s(prob.freq[ok]), float)
    s, a = prob.stroke[ok], prob.accel[ok]
    r = a / (w * w * s / 2.0)
    sig = np.sqrt(prob.sig_a[ok] ** 2 + (prob.sig_s / s) ** 2)
    z = tolerance_sigmas(int(ok.sum()))
    return ok, r, r / PERIODIC_MIN * np.exp(z * sig)


def accel_ratio(prob: Problem) -> dict[str, Any]:
    """``r = a / (w^2 s / 2)`` at every point with both readings, and the gain bound."""
    ok, r, bound = gain_bounds(prob)
    if not ok.any():
        return {"n_points": 0, "min": None, "median": None, "max": None,
                "periodic_min": PERIODIC_MIN, "gain_upper_bound": None}
    i = int(np.argmin(bound))
    return {"n_points": int(ok.sum()), "min": float(r.min()), "median": float(np.median(r)),
            "max": float(r.max()), "periodic_min": PERIODIC_MIN,
            "tolerance_sigmas": tolerance_sigmas(int(ok.sum())),
            # readings no periodic motion gives even through a true (unit-gain) chain
            "below_any_motion": int(np.sum(bound < 1.0)),
            "gain_upper_bound": float(bound[i]),
            "gain_bound_at": {"freq_cpm": float(prob.freq[ok][i]),
                              "spring_lb_in": float(prob.spring[ok][i]),
                              "added_weight_lb": float(prob.weight[ok][i]),
                              "valve_deg": _num(prob.valve[ok][i])}}


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _conditions(prob: Problem, closed_deg: float | None) -> NDArray[np.int64]:
    """An index per point of its physical condition (closed valve settings are one)."""
    valve = np.where(np.isfinite(prob.valve), prob.valve, -1.0)
    if closed_deg is not None:
        valve = np.where(valve >= closed_deg, closed_deg, valve)
    keys = np.column_stack([prob.freq, prob.spring, prob.weight, valve])
    _, inv = np.unique(keys, axis=0, return_inverse=True)
    return np.asarray(inv.ravel(), dtype=np.int64)


def _pooled(values: Arr, cond: NDArray[np.int64]) -> tuple[float, int]:
    """Within-condition sum of squares of the repeated readings and its degrees of freedom."""
    ss, dof = 0.0, 0
    for c in np.unique(cond):
        v = values[(cond == c) & np.isfinite(values)]
        if v.size >= 2:
            ss += float(np.sum((v - v.mean()) ** 2))
            dof += v.size - 1
    return ss, dof


def repeats(prob: Problem, closed_deg: float | None) -> dict[str, Any]:
    """Scatter of the repeated readings of one physical condition (pooled standard
    deviations, None without repeats)."""
    cond = _conditions(prob, closed_deg)
    s_ss, s_dof = _pooled(np.where(prob.has_s, prob.stroke, np.nan), cond)
    a_ss, a_dof = _pooled(_log_accel(prob), cond)
    return {"stroke_sd_in": math.sqrt(s_ss / s_dof) if s_dof else None, "stroke_dof": s_dof,
            "accel_log_sd": math.sqrt(a_ss / a_dof) if a_dof else None, "accel_dof": a_dof,
            "closed_deg": closed_deg, "_ss": (s_ss, a_ss)}


def _log_accel(prob: Problem) -> Arr:
    return np.where(prob.has_a, np.log(np.maximum(np.nan_to_num(prob.accel, nan=1.0), 1e-9)),
                    np.nan)


def floor(prob: Problem, closed_deg: float | None) -> dict[str, Any]:
    """The stroke rms and acceleration log-rms no model can go below (module docstring): the
    repeated readings' within-condition sum of squares, and the reading noise at the other
    readings, ``rms^2 >= (SS_within + (n - dof) sigma^2) / n``."""
    rep = repeats(prob, closed_deg)
    s_ss, a_ss = rep.pop("_ss")
    res_s = float(prob.sig_s)
    n_s, n_a = int(prob.has_s.sum()), int(prob.has_a.sum())
    s = math.sqrt((s_ss + (n_s - rep["stroke_dof"]) * res_s**2) / n_s) if n_s else None
    res_a = float(np.sqrt(np.mean(prob.sig_a[prob.has_a] ** 2))) if n_a else None
    a = (math.sqrt((a_ss + (n_a - rep["accel_dof"]) * res_a**2) / n_a)
         if n_a and res_a is not None else None)
    return {"stroke_rms_in": s, "accel_log_rms": a, "stroke_reading_in": res_s,
            "accel_reading_log": res_a, "repeats": rep}


def verdict(prob: Problem, stroke_model: Arr, accel_model: Arr,
            groups: list[tuple[str, NDArray[np.bool_]]]) -> dict[str, Any]:
    """``explained`` or ``unexplained`` with the reduced chi-squares, their noise limits and
    the groups that carry the misfit (see the module docstring)."""
    out: dict[str, Any] = {}
    misfit: list[dict[str, Any]] = []
    ok = True
    hs, ha = prob.has_s, prob.has_a
    zs = np.where(hs, (prob.stroke - stroke_model) / prob.sig_s, np.nan)
    za = np.where(ha, np.log(np.maximum(np.nan_to_num(prob.accel, nan=1.0), 1e-9)
                             / np.maximum(accel_model, 1e-9)) / prob.sig_a, np.nan)
    for kind, z, has in (("stroke", zs, hs), ("accel", za, ha)):
        n = int(has.sum())
        if n == 0:
            continue
        red = float(np.sum(z[has] ** 2) / n)
        limit = 1.0 + 3.0 * math.sqrt(2.0 / n)
        out[f"{kind}_chi2_per_point"] = red
        out[f"{kind}_chi2_limit"] = limit
        ok &= red <= limit
        for name, m in groups:
            mm = m & has
            if mm.sum() >= 2:
                zg = float(np.mean(z[mm]) * math.sqrt(mm.sum()))
                if abs(zg) > Z_GROUP:
                    misfit.append({"reading": kind, "group": name, "n_points": int(mm.sum()),
                                   "z": zg})
    misfit.sort(key=lambda d: -abs(d["z"]))
    return {"verdict": "explained" if ok and not misfit else "unexplained",
            "test": ("chi2/n <= 1 + 3 sqrt(2/n) per reading kind and no group's mean "
                     f"residual beyond {Z_GROUP:g} standard errors"),
            **out, "misfit": misfit}
