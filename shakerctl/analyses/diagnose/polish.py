"""Exact local polish of a zoomed fit (constant-machine clearance and its gain combination).

Why: the filtered acceleration peaks of an impacting link change steeply with the contact
stiffness.  On the thesis's test grid the exact chi-square of a clearance model has, at a given
gap, a valley about 2 % wide in stiffness (measured on a hidden-effect dataset: acceleration
chi-square 20 on the valley floor, 48 at 2 % off it), narrower than the node spacing of the
last zoomed table (about 10 %), so the zoomed interpolant's optimum lands on the valley's side
as often as on its floor.  Off the floor the readings of the impacting points are biased one
way, which an acceleration gain partly absorbs: the ``clearance+sensor_gain`` combination then
wins by the bias, not by a gain in the data.

The polish is a compass search on the exact model (:func:`shakerctl.solvers.steady.
steady_states`) along each physical parameter in turn, stiffness first, with halving steps from
half the zoomed table's node spacing; a combination's gain is not searched but solved at every
evaluation (the weighted mean of the ln-residuals of the accelerations, the least-squares gain,
within its bounds).  Only improvements are accepted, so the polish never worsens the fit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.diagnose.candidates import Candidate
from shakerctl.analyses.diagnose.context import Context
from shakerctl.analyses.diagnose.fit import Fit, Problem, Table

Arr = NDArray[np.float64]
#: smallest step, unit coordinate (about 0.25 % of the value for a parameter spanning a
#: decade: the exact chi-square of the impact readings falls by about 8 over 1.4 % of contact
#: stiffness near its floor, so coarser steps leave the fit -- and its score -- wherever the
#: search happened to stop)
MIN_STEP = 0.001
#: consecutive moves along one direction at one step size
MAX_MOVES = 3


def best_gain(prob: Problem, a: Arr, lo: float, hi: float) -> float:
    """The acceleration gain minimising the chi-square of ``gain * a`` (within bounds)."""
    ha = prob.has_a
    if not ha.any():
        return 1.0
    w = 1.0 / prob.sig_a[ha] ** 2
    r = np.log(prob.accel[ha]) - np.log(np.maximum(a[ha], 1e-9))
    return float(np.clip(np.exp(np.sum(w * r) / np.sum(w)), lo, hi))


def polish(cand: Candidate, tab: Table, prob: Problem, ctx: Context, fit: Fit,
           pred: tuple[Arr, Arr], objective: Callable[[Arr, Arr], float]
           ) -> tuple[Fit, tuple[Arr, Arr]]:
    """The fit (and its exact predictions) after the compass search on the exact model.

    ``tab`` is the table the fit came from (its node spacing sets the first step), ``pred``
    the exact predictions at ``fit``, ``objective(stroke, accel)`` the chi-square minimised.
    """
    base = cand.base or cand  # the physics (a gain combination's base candidate)
    n_phys = base.n_global
    gain_spec = cand.params[-1] if cand.base is not None else None

    def evaluate(phi: Arr) -> tuple[float, Arr, Arr, float]:
        theta = np.tile([float(p.to_phys(phi[q])) for q, p in enumerate(base.params)],
                        (prob.n, 1))
        s, a = base.evaluate(ctx, prob.freq, prob.spring, prob.weight, None, theta)
        s, a = np.asarray(s, dtype=float), np.asarray(a, dtype=float)
        gain = 1.0
        if gain_spec is not None:
            gain = best_gain(prob, a, gain_spec.min, gain_spec.max)
            a = a * gain
        return objective(s, a), s, a, gain

    cur = np.asarray(fit.phi[:n_phys], dtype=float).copy()
    best = objective(*pred)
    best_s, best_a = pred
    gain = float(gain_spec.to_phys(fit.phi[-1])) if gain_spec is not None else 1.0
    spacing = [float(ax[1] - ax[0]) for ax in tab.axes[:n_phys]]
    for q in list(range(n_phys - 1, -1, -1)) + [n_phys - 1]:  # stiffness, gap, stiffness
        step = 0.5 * spacing[q]
        while step >= MIN_STEP:
            moved = False
            for sign in (1.0, -1.0):
                for _ in range(MAX_MOVES):
                    trial = cur.copy()
                    trial[q] = float(np.clip(cur[q] + sign * step, 0.0, 1.0))
                    if trial[q] == cur[q]:
                        break
                    chi, s, a, g = evaluate(trial)
                    if chi >= best:
                        break
                    cur, best, best_s, best_a, gain = trial, chi, s, a, g
                    moved = True
                if moved:
                    break
            step *= 0.5
    phi = cur if gain_spec is None else np.append(cur, gain_spec.to_phi(gain))
    return dataclasses.replace(fit, phi=np.asarray(phi, dtype=float), cost=best), (best_s, best_a)
