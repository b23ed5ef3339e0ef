"""Fitted parameters in the lmfit manner: value, bounds, standard error and correlations.

The covariance is ``(J^T J)^-1`` scaled by the reduced chi-square over the parameters not
pinned at a bound (those get no standard error), in the fit's coordinates (the unit coordinate
of a global parameter, the log of a per-angle one); standard errors are carried to the
physical value by the coordinate's derivative, and correlations do not depend on it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from shakerctl.analyses.diagnose.fit import Fit, Problem, Table


@dataclass(frozen=True)
class ParamEstimate:
    """A fitted parameter in the lmfit manner."""

    name: str
    value: float
    stderr: float | None
    min: float
    max: float
    group: float | None = None  # valve angle for per-angle parameters
    #: correlations with the other free parameters (lmfit's ``correl``), by their labels
    correl: dict[str, float] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """The name, with its valve angle for a per-angle parameter."""
        return self.name if self.group is None else f"{self.name}[{self.group:g} deg]"

    @property
    def at_bound(self) -> bool:
        span = self.max - self.min
        return bool(min(abs(self.value - self.min), abs(self.max - self.value)) < 1e-3 * span)


def estimates(tab: Table, prob: Problem, fit: Fit) -> list[ParamEstimate]:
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
    out: list[ParamEstimate] = []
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
        out.append(ParamEstimate(p.name, float(p.to_phys(fit.phi[q])),
                                 None if e is None else e * d, p.lo, p.hi, correl=correl(q)))
    if cand.local is not None:
        k = nglob
        for g, ang in enumerate(prob.groups):
            if not present[g]:
                continue
            val = float(np.exp(fit.lnlocal[g]))
            e = errs[k]
            out.append(ParamEstimate(cand.local.name, val, None if e is None else e * val,
                                     cand.local.lo, cand.local.hi, float(ang), correl(k)))
            k += 1
    return out
