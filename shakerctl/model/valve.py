"""The metering valve: spool angle -> open area -> damping coefficient.

Kramer (1967): a manually rotated spool and a valve body, each with a 1-3/8 in passage; fully
open at 0 deg, fully closed at about 65 deg.  The thesis gives no damping law, only the
coefficients it fitted per test point (Tables 5-6).  This module's law, calibrated to them:

* open area: the lens where two circles of diameter ``d`` overlap, their centres a distance
  ``e = d * theta / theta_closed`` apart (the spool passage sweeps across the body passage);
* damping: ``C = c_floor + c_orifice / (a + a_leak)^n`` with ``a`` the open-area fraction,
  ``n = 2`` (turbulent orifice, linearised: the pressure drop grows as 1/A^2), ``c_floor`` the
  damping with the valve wide open (passages, seals) and ``a_leak`` the leakage past the closed
  spool, which keeps the closed-valve damping finite.

Every part of shakerctl that speaks of a valve angle goes through :func:`damping_lb_s_in`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from shakerctl.model.params import ValveParams


def open_area_fraction(valve_deg: ArrayLike, closed_deg: float = 65.0) -> NDArray[np.float64]:
    """Open area as a fraction of one passage's area (1 at 0 deg, 0 from ``closed_deg`` on).

    Lens of two equal circles of radius ``r`` at centre distance ``e``:
    ``A = 2 r^2 acos(e / 2r) - (e/2) sqrt(4 r^2 - e^2)``, here with ``e / 2r = theta / theta_c``
    ... normalised by ``pi r^2``.
    """
    x = np.clip(np.asarray(valve_deg, dtype=float) / closed_deg, 0.0, 1.0)
    return (2.0 * np.arccos(x) - 2.0 * x * np.sqrt(1.0 - x**2)) / np.pi


def damping_lb_s_in(valve_deg: ArrayLike, valve: ValveParams) -> NDArray[np.float64]:
    """Damping coefficient C (lb-s/in) of the cylinder-valve combination at a spool angle."""
    a = open_area_fraction(valve_deg, valve.closed_deg)
    return np.asarray(valve.c_floor_lb_s_in
                      + valve.c_orifice_lb_s_in / (a + valve.leak_area_frac) ** valve.area_exponent)


def open_damping_lb_s_in(valve: ValveParams) -> float:
    return float(damping_lb_s_in(0.0, valve))


def closed_damping_lb_s_in(valve: ValveParams) -> float:
    return float(damping_lb_s_in(valve.closed_deg, valve))


def valve_deg_for_damping(damping: ArrayLike, valve: ValveParams) -> NDArray[np.float64]:
    """Inverse of :func:`damping_lb_s_in` on ``[0, closed_deg]`` (clipped to that range).

    The law is monotone in the angle, so the inverse is unique; it is solved on a fine table
    and refined by linear interpolation.
    """
    grid = np.linspace(0.0, valve.closed_deg, 4001)
    table = damping_lb_s_in(grid, valve)
    return np.interp(np.asarray(damping, dtype=float), table, grid)


@dataclass(frozen=True)
class FitParam:
    """One fitted parameter in the lmfit manner."""

    name: str
    value: float
    stderr: float | None
    min: float
    max: float

    def summary(self) -> dict[str, float | str | None]:
        return {"name": self.name, "value": self.value, "stderr": self.stderr,
                "min": self.min, "max": self.max}


@dataclass(frozen=True)
class ValveCalibration:
    """Least-squares fit of the valve law to tabulated damping coefficients."""

    valve: ValveParams
    params: tuple[FitParam, ...]
    valve_deg: NDArray[np.float64]
    freq_cpm: NDArray[np.float64]
    added_weight_lb: NDArray[np.float64]
    damping_data: NDArray[np.float64]
    damping_model: NDArray[np.float64]

    @property
    def log_residuals(self) -> NDArray[np.float64]:
        """``ln(C_data / C_model)`` per point."""
        return np.asarray(np.log(self.damping_data / self.damping_model))

    @property
    def rms_log(self) -> float:
        return float(np.sqrt(np.mean(self.log_residuals**2)))

    def summary(self) -> dict[str, object]:
        return {
            "params": [p.summary() for p in self.params],
            "rms_log_residual": self.rms_log,
            "points": [
                {"freq_cpm": float(f), "added_weight_lb": float(w), "valve_deg": float(a),
                 "damping_thesis_lb_s_in": float(d), "damping_model_lb_s_in": float(m),
                 "log_residual": float(r)}
                for f, w, a, d, m, r in zip(self.freq_cpm, self.added_weight_lb, self.valve_deg,
                                            self.damping_data, self.damping_model,
                                            self.log_residuals, strict=True)
            ],
        }

    def fit_report(self) -> str:
        lines = ["[[Valve calibration]]  C = c_floor + c_orifice / (a + a_leak)^2",
                 f"    points = {len(self.damping_data)}, rms ln-residual = {self.rms_log:.3f}",
                 "[[Variables]]"]
        for p in self.params:
            err = f"+/- {p.stderr:.3g}" if p.stderr is not None else "(no stderr)"
            lines.append(f"    {p.name:<22} {p.value:10.5g} {err}  bounds [{p.min:g}, {p.max:g}]")
        return "\n".join(lines)


_FIT_NAMES = ("c_floor_lb_s_in", "c_orifice_lb_s_in", "leak_area_frac", "closed_deg")
_FIT_BOUNDS = ((0.0, 10.0), (1e-6, 100.0), (1e-6, 1.0), (40.0, 90.0))


def calibrate(valve_deg: ArrayLike, damping: ArrayLike, start: ValveParams,
              freq_cpm: ArrayLike | None = None,
              added_weight_lb: ArrayLike | None = None) -> ValveCalibration:
    """Fit ``c_floor``, ``c_orifice``, ``a_leak`` and the closing angle to (angle, C) data.

    The fit is in ln C (the tabulated coefficients scatter multiplicatively, by a factor up
    to 2 between frequencies at one angle); ``n`` stays at ``start.area_exponent``.
    Standard errors come from the Jacobian, scaled by the residual variance.
    """
    th = np.asarray(valve_deg, dtype=float)
    cd = np.asarray(damping, dtype=float)

    def model(p: NDArray[np.float64]) -> ValveParams:
        return replace(start, **dict(zip(_FIT_NAMES, map(float, p), strict=True)))

    def resid(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.log(damping_lb_s_in(th, model(p))) - np.log(cd))

    x0 = np.array([getattr(start, n) for n in _FIT_NAMES], dtype=float)
    lo = np.array([b[0] for b in _FIT_BOUNDS])
    hi = np.array([b[1] for b in _FIT_BOUNDS])
    sol = least_squares(resid, np.clip(x0, lo, hi), bounds=(lo, hi), x_scale="jac")
    dof = max(len(cd) - len(x0), 1)
    s2 = float(np.sum(sol.fun**2)) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        errs: list[float | None] = [float(np.sqrt(v)) if v >= 0 else None for v in np.diag(cov)]
    except np.linalg.LinAlgError:
        errs = [None] * len(x0)
    fitted = model(sol.x)
    nan = np.full(th.shape, np.nan)
    return ValveCalibration(
        valve=fitted,
        params=tuple(FitParam(n, float(v), e, b[0], b[1])
                     for n, v, e, b in zip(_FIT_NAMES, sol.x, errs, _FIT_BOUNDS, strict=True)),
        valve_deg=th,
        freq_cpm=nan if freq_cpm is None else np.asarray(freq_cpm, dtype=float),
        added_weight_lb=nan if added_weight_lb is None else np.asarray(added_weight_lb, float),
        damping_data=cd,
        damping_model=damping_lb_s_in(th, fitted),
    )
