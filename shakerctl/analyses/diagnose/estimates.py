"""Fitted parameters in the lmfit manner: value, bounds, standard error and correlations.

Each estimate is the candidate's :class:`~shakerctl.model.parameter.Parameter` with its fitted
value, standard error and correlations filled in (a per-angle one with its valve angle).

The covariance is ``(J^T J)^-1`` scaled by the reduced chi-square over the parameters not
pinned at a bound (those get no standard error), in the fit's coordinates (the unit coordinate
of a global parameter, the log of a per-angle one); standard errors are carried to the
physical value by the coordinate's derivative, and correlations do not depend on it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from shakerctl.analyses.diagnose.fit import Fit, Problem, Table
from shakerctl.model.parameter import Parameter


def estimates(tab: Table, prob: Problem, fit: Fit) -> list[Parameter]:
    """Parameter values and standard errors (covariance scaled by the reduced chi-square)."""
    cand = tab.cand
    nglob = cand.n_global
    present = np.isfinite(fit.lnlocal) if cand.local is not None else np.zeros(0, bool)
    npar = nglob + int(present.sum())
    errs: list[float | None] = [None] * npar
    corr, idx = np.zeros((0, 0)), np.zeros(0, dtype=np.intp)
    if fit.jac is not None and npar:
        # lmfit manner: covariance (J^T J)^-1 scaled by the reduced chi-square, over the
        # parameters not pinned at a bound (those get no stderr)
        x = np.concatenate([fit.phi, fit.lnlocal[present]]) if npar else np.zeros(0)
        lo = np.concatenate([np.zeros(nglob), np.full(npar - nglob, tab.axes[0][0]
                                                      if cand.local is not None else 0.0)])
        hi = np.concatenate([np.ones(nglob), np.full(npar - nglob, tab.axes[0][-1]
                                                     if cand.local is not None else 0.0)])
        span = np.maximum(hi - lo, 1e-12)
        free = (np.minimum(x - lo, hi - x) > 1e-3 * span) & (np.linalg.norm(fit.jac, axis=0)
                                                              > 1e-9)
        dof = max(fit.n_res - npar, 1)
        redchi = fit.cost / dof
        if free.any():
            jac = fit.jac[:, free]
            jtj = jac.T @ jac
            try:
                if np.linalg.cond(jtj) < 1e14:
                    cov = np.linalg.inv(jtj) * redchi
                    fe = [float(np.sqrt(v)) if v > 0 else None for v in np.diag(cov)]
                    for i, e in zip(np.flatnonzero(free), fe, strict=True):
                        errs[int(i)] = e
                    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
                    with np.errstate(divide="ignore", invalid="ignore"):
                        corr = cov / np.outer(sd, sd)
                    idx = np.flatnonzero(free)
            except np.linalg.LinAlgError:
                pass
    out: list[Parameter] = []
    labels = [p.name for p in cand.params] + (
        [f"{cand.local.name}[{ang:g} deg]" for g, ang in enumerate(prob.groups) if present[g]]
        if cand.local is not None else [])

    def correl(k: int) -> dict[str, float]:
        hit = np.flatnonzero(idx == k)
        if not hit.size:
            return {}
        row = corr[hit[0]]
        return {labels[int(j)]: float(row[m]) for m, j in enumerate(idx)
                if j != k and np.isfinite(row[m])}

    for q, p in enumerate(cand.params):
        e = errs[q]
        d = p.dphys_dphi(float(fit.phi[q]))
        out.append(p.with_estimate(float(p.to_phys(fit.phi[q])), None if e is None else e * d,
                                   correl(q)))
    if cand.local is not None:
        k = nglob
        for g, ang in enumerate(prob.groups):
            if not present[g]:
                continue
            val = float(np.exp(fit.lnlocal[g]))
            e = errs[k]
            out.append(cand.local.with_estimate(val, None if e is None else e * val, correl(k),
                                                float(ang)))
            k += 1
    return out


def bound_note(estimates: Sequence[Parameter]) -> str | None:
    """The fit report's note on the fitted parameters at a bound of their fitting range, each
    marked where that bound is its effect's declared physical limit (None: none at a bound)."""
    from shakerctl.effects.base import declared_parameters

    declared = declared_parameters()

    def where(e: Parameter) -> str:
        d = declared.get(e.name)
        side = e.min if abs(e.value - e.min) <= abs(e.value - e.max) else e.max
        limit = d is not None and side in (d.min, d.max)
        return f"{e.label} = {e.value:.4g}" + (" (its physical limit)" if limit else "")

    pinned = [where(e) for e in estimates if e.at_bound]
    if not pinned:
        return None
    return ("The chosen model has parameters at a bound of their fitting range ("
            + ", ".join(pinned) + "): the data want more than the range allows, and a fit "
            "pinned at a physical limit does not explain them.")


def rounded(value: float, stderr: float | None, err_digits: int = 2) -> str:
    """A fitted value rounded to its standard error: ``58.7 +/- 7.5``.

    The error to ``err_digits`` significant digits and the value to the same decimal place;
    ``not determined (60 +/- 100)`` where the error is as large as the value (the data do not
    separate it from zero); without an error, the value to 4 significant digits and
    ``(stderr n/a)``.

    References
    ----------
    JCGM 100:2008, *Evaluation of measurement data -- Guide to the expression of uncertainty
    in measurement* (GUM), 7.2.6: an uncertainty to at most two significant digits, the
    estimate rounded to be consistent with it.
    """
    import math

    if stderr is None or not math.isfinite(stderr):
        return f"{value:.4g} (stderr n/a)"
    if stderr <= 0.0:
        return f"{value:.6g} +/- 0"
    place = math.floor(math.log10(stderr)) - (err_digits - 1)

    def at(x: float) -> str:
        if place >= 0:
            return f"{round(x / 10.0**place) * 10**place:.0f}"
        return f"{x:.{-place}f}"

    text = f"{at(value)} +/- {at(stderr)}"
    return f"not determined ({text})" if stderr >= abs(value) else text
