"""Shared hardware: one acceleration gain for every machine of a file.

Both of the thesis's machines were recorded with one accelerometer chain (Kramer (1967), Test
Apparatus: one Endevco 2219E accelerometer, Kistler charge and power amplifiers, one
Visicorder).  A gain error of that chain is one number for both machines, so a diagnosis of
a file with both fits it jointly: the joint objective at a gain ``g`` is the sum over the
machines of the best score any candidate reaches with every acceleration reading divided by
``g`` (the readings' standard deviations unchanged, so a model's accelerations times ``g`` are
scored exactly as the gain candidate scores them)::

    J(g) = sum_m min_c S_{m,c}(a / g)

minimised over ``g`` in the gain's range (a log-spaced grid, then Brent's method in ``ln g``
between the best node's neighbours).  The gain is kept only when it earns its place like any other
parameter: ``J(g*) + ln N + prior < J(1) - margin`` (``N`` the file's readings, the prior the
sensor-gain candidate's; :mod:`.candidates`), and only when no machine's readings rule it out:
a joint gain above a machine's model-free bound (:func:`.checks.gain_bounds`) means the
shared-gain hypothesis fails for that machine, and each machine is reported as it is alone
(its own gain candidates fitted within its own bound).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

GRID_NODES = 13
#: Brent's absolute tolerance in ln g (the bracket is two grid intervals, 0.35 in ln g)
BRENT_XTOL_LN = 1e-4
#: how well the search places the joint gain, in ln g (Brent's tolerance with room for an
#: objective that is only piecewise smooth): a bound closer than this to the gain leaves the
#: contradiction undecided
GAIN_TOL_LN = 1e-3


@dataclass(frozen=True)
class SharedGain:
    """The joint gain: its value, the joint objective there and at 1, and whether kept."""

    value: float
    objective: float
    objective_at_one: float
    penalty: float
    #: the gain earns its place (before the machines' bounds are asked)
    earned: bool
    machines: tuple[str, ...]
    grid: tuple[tuple[float, float], ...]  #: (gain, J) at the grid's nodes
    #: the machines' model-free gain bounds (:func:`.checks.gain_bounds`; None: no bound)
    bounds: tuple[float | None, ...] = ()

    @property
    def contradicted_by(self) -> tuple[str, ...]:
        """The machines whose readings rule the earned joint gain out (their model-free bound
        is below it): the shared-gain hypothesis fails for them."""
        if not self.earned:
            return ()
        return tuple(m for m, b in zip(self.machines, self.bounds, strict=True)
                     if b is not None and b < self.value)

    @property
    def kept(self) -> bool:
        """The gain earns its place and no machine's readings rule it out."""
        return self.earned and not self.contradicted_by

    @property
    def robust(self) -> bool:
        """Whether no machine's bound lies within :data:`GAIN_TOL_LN` of the earned gain (a
        contradiction the search's precision cannot decide)."""
        return not self.earned or all(b is None or abs(math.log(self.value / b)) > GAIN_TOL_LN
                                      for b in self.bounds)

    @property
    def hypothesis(self) -> str:
        """``"kept"``, ``"not needed"`` (no gain earns its place) or ``"contradicted"``."""
        if self.kept:
            return "kept"
        return "contradicted" if self.earned else "not needed"

    def summary(self) -> dict[str, Any]:
        return {"accel_gain": self.value if self.kept else 1.0, "fitted_gain": self.value,
                "kept": self.kept, "hypothesis": self.hypothesis,
                "decision_robust": self.robust,
                "contradicted_by": list(self.contradicted_by),
                "gain_upper_bounds": dict(zip(self.machines, self.bounds, strict=True)),
                "machines": list(self.machines),
                "joint_score": self.objective + (self.penalty if self.earned else 0.0),
                "joint_score_without_gain": self.objective_at_one,
                "profile": [{"accel_gain": g, "joint_objective": j} for g, j in self.grid]}


def minimise_log(f: Callable[[float], float], lo: float, hi: float,
                 nodes: int = GRID_NODES, xtol_ln: float = BRENT_XTOL_LN,
                 also: float | None = None,
                 f_many: Callable[[list[float]], list[float]] | None = None
                 ) -> tuple[float, float, list[tuple[float, float]], float | None]:
    """Minimum of ``f`` on ``[lo, hi]``: a log-spaced grid, then Brent's method (parabolic
    interpolation safeguarded by golden sections) in ``ln x`` between the best node's
    neighbours, to ``xtol_ln``.  Returns ``(x*, f(x*), grid, f(also))`` (``also`` evaluated
    with the grid; None without it).  ``f_many`` evaluates ``f`` at a list of points at once
    (in parallel, say; default one after the other).

    References
    ----------
    Brent, R. P. (1973), *Algorithms for Minimization without Derivatives*, ch. 5
    (``scipy.optimize.minimize_scalar(method="bounded")``).
    """
    from scipy.optimize import minimize_scalar

    xs = np.geomspace(lo, hi, nodes)
    many = f_many if f_many is not None else (lambda pts: [f(p) for p in pts])
    extra = [] if also is None else [float(also)]
    vals = many([float(x) for x in xs] + extra)
    f_also = vals.pop() if extra else None
    i = int(np.argmin(vals))
    a, b = math.log(xs[max(i - 1, 0)]), math.log(xs[min(i + 1, nodes - 1)])
    best_x, best_v = float(xs[i]), float(vals[i])
    res = minimize_scalar(lambda u: f(math.exp(float(u))), bounds=(a, b), method="bounded",
                          options={"xatol": xtol_ln})
    if float(res.fun) < best_v:
        best_x, best_v = math.exp(float(res.x)), float(res.fun)
    return best_x, best_v, [(float(x), float(v)) for x, v in zip(xs, vals, strict=True)], f_also
