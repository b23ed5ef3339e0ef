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
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from shakerctl.errors import InputError
from shakerctl.model.parameter import Parameter, correlations
from shakerctl.model.params import ValveParams
from shakerctl.model.ranges import RANGES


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


FIT_NAMES = ("c_floor_lb_s_in", "c_orifice_lb_s_in", "leak_area_frac", "closed_deg")


@dataclass(frozen=True)
class LawFit:
    """A least-squares fit of the law in ln C: the fitted law, its parameters (value, bounds,
    standard error and correlations) and which of them the solver left at a bound."""

    valve: ValveParams
    params: tuple[Parameter, ...]
    at_bound: tuple[bool, ...]
    rms_log: float
    n_points: int

    @property
    def correlation(self) -> dict[str, float]:
        """``"a|b"`` -> correlation of the free parameters."""
        return correlations(self.params)


def _bounds(start: ValveParams, names: tuple[str, ...]) -> tuple[NDArray[Any], NDArray[Any]]:
    """The plausible ranges of the scenario's valve keys (the closure within the valve's
    travel)."""
    lo = np.array([RANGES[n].lo for n in names], dtype=float)
    hi = np.array([min(RANGES[n].hi, start.max_deg) if n == "closed_deg" else RANGES[n].hi
                   for n in names], dtype=float)
    return lo, hi


def fit_law(valve_deg: NDArray[np.float64], damping: NDArray[np.float64], start: ValveParams,
            *, fit_closed: bool = False) -> LawFit:
    """Fit ``c_floor``, ``c_orifice``, ``a_leak`` and (``fit_closed``) the closing angle to
    (angle, C) data: least squares of ``ln C_model - ln C_data``.

    The fit is in ln C (the tabulated coefficients of Kramer (1967) Tables 5-6 scatter
    multiplicatively, by a factor up to 2 between frequencies at one angle); ``n`` stays at
    ``start.area_exponent``, ``closed_deg`` at ``start.closed_deg`` unless fitted.  Bounds: the
    plausible ranges of the scenario's keys.  Standard errors in the lmfit manner (the
    covariance ``(J'J)^-1`` scaled by the reduced chi-square, over the parameters not at a
    bound), with their correlations.  Two starts (``start`` and one read off the data) are
    tried and the lower cost kept.

    Raises
    ------
    InputError
        Fewer points than free parameters.
    """
    names = FIT_NAMES if fit_closed else FIT_NAMES[:3]
    th = np.asarray(valve_deg, dtype=float)
    cd = np.asarray(damping, dtype=float)
    if len(cd) < len(names):
        raise InputError(f"{len(cd)} usable point(s) for {len(names)} parameters "
                         f"({', '.join(names)}); the fit needs at least {len(names)}")
    lo, hi = _bounds(start, names)

    def law(p: NDArray[np.float64]) -> ValveParams:
        return replace(start, **dict(zip(names, map(float, p), strict=True)))

    def resid(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.log(damping_lb_s_in(th, law(p))) - np.log(cd))

    x_law = np.array([getattr(start, n) for n in names], dtype=float)
    # a start read off the data: the floor below the smallest C, the orifice term through
    # the largest C with the start's leak
    c_floor0 = 0.5 * float(cd.min())
    a_max = float(open_area_fraction(th[np.argmax(cd)], start.closed_deg))
    c_orifice0 = max(float(cd.max()) - c_floor0, 1e-3) * (a_max + start.leak_area_frac) ** 2
    x_data = x_law.copy()
    x_data[:2] = c_floor0, c_orifice0
    best = None
    for x0 in (x_law, x_data):
        sol = least_squares(resid, np.clip(x0, lo, hi), bounds=(lo, hi), x_scale="jac")
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    span = hi - lo
    at_bound = (best.active_mask != 0) | (np.abs(best.x - lo) <= 1e-9 * span) \
        | (np.abs(hi - best.x) <= 1e-9 * span)
    free = np.flatnonzero(~at_bound)
    dof = len(cd) - len(names)
    errs: list[float | None] = [None] * len(names)
    corr: list[dict[str, float]] = [{} for _ in names]
    jac = best.jac[:, free]
    if dof > 0 and len(free) and np.linalg.matrix_rank(jac) == len(free):
        s2 = float(np.sum(best.fun**2)) / dof
        cov = np.linalg.inv(jac.T @ jac) * s2
        sd = np.sqrt(np.diag(cov))
        for j, i in enumerate(free):
            errs[i] = float(sd[j])
        for a in range(len(free)):
            for b in range(a + 1, len(free)):
                if sd[a] > 0 and sd[b] > 0:  # an exact fit has no scatter to correlate
                    r = float(cov[a, b] / (sd[a] * sd[b]))
                    corr[free[a]][names[free[b]]] = corr[free[b]][names[free[a]]] = r
    params = tuple(Parameter(n, float(v), float(lo_), float(hi_), _interest(n, lo_, hi_), e,
                             correl=c)
                   for n, v, e, c, lo_, hi_ in zip(names, best.x, errs, corr, lo, hi, strict=True))
    return LawFit(law(best.x), params, tuple(bool(b) for b in at_bound),
                  float(np.sqrt(np.mean(best.fun**2))), len(cd))


def _interest(name: str, lo: float, hi: float) -> tuple[float, float]:
    """The range of interest of a fitted key of the law: its typical range, within the
    bounds ``[lo, hi]``."""
    rng = RANGES[name]
    return max(rng.typical_lo, float(lo)), min(rng.typical_hi, float(hi))
