"""Shared hardware: an effect on a piece the file's machines share takes one value on all.

A scenario's ``[diagnose] shared`` names the hardware roles the machines of a measured file
have in common (:data:`shakerctl.effects.base.ROLES`; the thesis's machines share the
accelerometer chain, the beam and its blocks, the tractor hitch and the crank).  Where two or
more machines' named models hold the same effect on a shared role, its global parameters are
fitted jointly: one value for every machine, the machines' other parameters (another effect
of a pair, the per-angle damping) their own.  The joint least squares runs on each machine's
whole-range table of its named model (the surrogate of :mod:`.fit`); every machine's model is
then evaluated exactly at the joint values and scored as any candidate.

The shared hypothesis holds unless the data reject it: the joint models' scores, with the
shared parameters' BIC penalty counted once over all the machines' readings, against the
machines' own fits::

    J_shared   = sum_m S_m(theta*) - n_e sum_m ln N_m + n_e ln(sum_m N_m)
    J_separate = sum_m S_m(theta_m)
    kept       = J_shared < J_separate + MARGIN

(``n_e`` the effect's parameters, ``N_m`` a machine's readings).  Kept, the machines' named
models carry the joint values and their standard errors; rejected, each machine keeps its own
and the diagnosis says that the shared hypothesis fails for that effect.  A decision within the
scores' numerical tolerance of the threshold is reported as not robust.  An effect that one
machine names and the others do not is left to each machine's own diagnosis.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from shakerctl.analyses.diagnose import checks
from shakerctl.analyses.diagnose.context import Context
from shakerctl.analyses.diagnose.fit import (
    Fit,
    Problem,
    _residual_jacobian,
    _residuals,
    surrogate_predict,
)
from shakerctl.analyses.diagnose.result import CandidateResult, MachineDiagnosis, groups
from shakerctl.effects import EFFECTS
from shakerctl.model.parameter import Parameter

Arr = NDArray[np.float64]


@dataclass(frozen=True)
class MachinePass:
    """What a machine's diagnosis fitted: its readings as fitted (divided by a joint gain),
    the beam damping, the fitted candidates by name, and the joint gain applied (None)."""

    prob: Problem
    beam_damping_ratio: float
    fitted: Mapping[str, Any]  #: name -> :class:`.core._Fitted`
    gain: float | None = None

    def named(self, md: MachineDiagnosis) -> Any:
        """The fitted candidate of the machine's named model (its physical part at a joint
        gain, the gain being applied to the readings)."""
        key = md.best_effect
        if self.gain is not None:
            key = "baseline" if key == "sensor_gain" else key.removesuffix("+sensor_gain")
        return self.fitted.get(key)


@dataclass(frozen=True)
class SharedFit:
    """One effect on a shared role fitted to the machines that name it."""

    role: str
    effect: str
    machines: tuple[str, ...]
    params: tuple[Parameter, ...]  #: the joint values, with standard errors
    separate: Mapping[str, Mapping[str, float]]  #: each machine's own values
    joint_score: float
    separate_score: float
    kept: bool
    robust: bool

    def summary(self) -> dict[str, Any]:
        return {"role": self.role, "effect": self.effect, "machines": list(self.machines),
                "hypothesis": "kept" if self.kept else "contradicted",
                "params": {p.name: p.value for p in self.params},
                "stderr": {p.name: p.stderr for p in self.params},
                "separate_params": {m: dict(v) for m, v in self.separate.items()},
                "joint_score": self.joint_score, "separate_score": self.separate_score,
                "decision_robust": self.robust}


def share_hardware(out: Mapping[str, MachineDiagnosis], passes: Mapping[str, MachinePass],
                   contexts: Mapping[str, Context], roles: Sequence[str], margin: float
                   ) -> dict[str, MachineDiagnosis]:
    """The machines' diagnoses with every effect on a shared role that two or more of them
    name fitted jointly (see the module docstring); ``checks["shared"]`` of each machine lists
    the joint fits it takes part in."""
    from shakerctl.analyses.diagnose.core import result_at

    new = dict(out)
    for name, cls in EFFECTS.items():
        if cls.role() not in roles:
            continue
        ms = tuple(m for m, d in out.items()
                   if name in d.best_effect.split("+") and passes[m].named(d) is not None)
        if len(ms) < 2:
            continue
        fds = [passes[m].named(out[m]) for m in ms]
        shared_names = [p.name for p in cls.parameters]
        fits, params = _joint_fit(fds, [passes[m].prob for m in ms], shared_names)
        if fits is None:
            continue
        results = {m: _named_as(result_at(fd, passes[m].prob, contexts[m], fit, params),
                                passes[m].gain)
                   for m, fd, fit in zip(ms, fds, fits, strict=True)}
        n = {m: int(passes[m].prob.has_s.sum() + passes[m].prob.has_a.sum()) for m in ms}
        credit = len(shared_names) * (sum(np.log(v) for v in n.values())
                                      - np.log(sum(n.values())))
        joint = float(sum(r.score for r in results.values()) - credit)
        separate = float(sum(out[m].chosen.score for m in ms))
        kept = joint < separate + margin
        tol = sum(max(results[m].score_tol, out[m].chosen.score_tol) for m in ms)
        fit = SharedFit(cls.role(), name, ms, params,
                        {m: {k: out[m].chosen.params[k] for k in shared_names} for m in ms},
                        joint, separate, kept, abs(joint - separate - margin) > tol)
        for m in ms:
            d = new[m]
            info = [*d.checks.get("shared", []), fit.summary()]
            if kept:
                d = _with_result(d, results[m])
            new[m] = dataclasses.replace(d, checks={**d.checks, "shared": info})
    return new


def _named_as(r: CandidateResult, gain: float | None) -> CandidateResult:
    """The joint result as the machine's named model carries it: at a joint gain, with the
    gain (:meth:`.result.CandidateResult.with_gain`)."""
    from shakerctl.analyses.diagnose.candidates import SENSOR_PRIOR_PENALTY

    return r if gain is None else r.with_gain(gain, SENSOR_PRIOR_PENALTY)


def _with_result(md: MachineDiagnosis, r: CandidateResult) -> MachineDiagnosis:
    """The machine's diagnosis with its named model's result replaced by the joint one (the
    verdict judged again on it)."""
    r = dataclasses.replace(r, widened=md.chosen.widened)
    cands = tuple(r if c.effect == r.effect else c for c in md.candidates)
    verdict = checks.verdict(md.problem, r.stroke_model, r.accel_model, groups(md.problem))
    return dataclasses.replace(md, candidates=cands,
                               checks={**md.checks, "verdict": verdict})


def _joint_fit(fds: Sequence[Any], probs: Sequence[Problem], names: Sequence[str]
               ) -> tuple[list[Fit] | None, tuple[Parameter, ...]]:
    """The joint least squares of the machines' tables with the parameters ``names`` shared:
    each machine's fit at the joint values, and the shared parameters with their standard
    errors (``(J^T J)^-1`` scaled by the reduced chi-square, as :mod:`.estimates`).  None
    where the machines' ranges of a shared parameter do not overlap."""
    specs = []
    for q_name in names:
        ps = [next(p for p in fd.cand.params if p.name == q_name) for fd in fds]
        lo, hi = max(p.min for p in ps), min(p.max for p in ps)
        if not lo < hi:
            return None, ()
        specs.append(dataclasses.replace(ps[0], min=lo, max=hi, interest=(lo, hi)))
    layout = []  # per machine: (indices of shared params in its globals, free globals, present)
    x0: list[float] = []
    lo_b: list[float] = []
    hi_b: list[float] = []
    for spec in specs:
        vals = [_value(fd, spec.name) for fd in fds]
        start = float(np.exp(np.mean(np.log(vals)))) if spec.log else float(np.mean(vals))
        x0.append(float(spec.to_phi(spec.clip(start))))
        lo_b.append(0.0)
        hi_b.append(1.0)
    for fd in fds:
        pnames = [p.name for p in fd.cand.params]
        sh = [pnames.index(s.name) for s in specs]
        free = [q for q in range(len(pnames)) if q not in sh]
        present = (np.isfinite(fd.fit.lnlocal) if fd.cand.local is not None
                   else np.zeros(0, bool))
        layout.append((sh, free, present, len(x0)))
        x0 += [float(fd.fit.phi[q]) for q in free]
        lo_b += [0.0] * len(free)
        hi_b += [1.0] * len(free)
        if fd.cand.local is not None:
            ax = fd.coarse.axes[0]
            x0 += [float(np.clip(v, ax[0], ax[-1])) for v in fd.fit.lnlocal[present]]
            lo_b += [float(ax[0])] * int(present.sum())
            hi_b += [float(ax[-1])] * int(present.sum())

    def unpack(x: Arr, k: int) -> tuple[Arr, Arr]:
        fd = fds[k]
        sh, free, present, at = layout[k]
        phi = np.array(fd.fit.phi, dtype=float)
        for j, q in enumerate(sh):
            phi[q] = fd.cand.params[q].to_phi(specs[j].to_phys(x[j]))
        phi[free] = x[at:at + len(free)]
        lnl = np.array(fd.fit.lnlocal, dtype=float)
        if fd.cand.local is not None:
            lnl[present] = x[at + len(free):at + len(free) + int(present.sum())]
        return np.clip(phi, 0.0, 1.0), lnl

    def residuals(x: Arr) -> Arr:
        parts = []
        for k, (fd, prob) in enumerate(zip(fds, probs, strict=True)):
            phi, lnl = unpack(x, k)
            idx = np.arange(prob.n)
            parts.append(_residuals(prob, idx, *surrogate_predict(fd.coarse, prob, idx, phi,
                                                                  lnl)))
        return np.concatenate(parts)

    lo_a, hi_a = np.array(lo_b), np.array(hi_b)
    x_start = np.clip(np.array(x0), lo_a + 1e-12, hi_a - 1e-12)
    sol = least_squares(residuals, x_start, bounds=(lo_a, hi_a), method="trf",
                        x_scale=np.maximum(hi_a - lo_a, 1e-9), diff_step=1e-6)
    fits = []
    for k, (fd, prob) in enumerate(zip(fds, probs, strict=True)):
        phi, lnl = unpack(sol.x, k)
        idx = np.arange(prob.n)
        r = _residuals(prob, idx, *surrogate_predict(fd.coarse, prob, idx, phi, lnl))
        present = layout[k][2]
        jac = (_residual_jacobian(fd.coarse, prob, idx, phi, lnl, present)
               if fd.coarse.spline is not None else None)
        fits.append(Fit(phi, lnl, float(r @ r), jac, len(r)))
    return fits, tuple(_estimated(specs, sol))


def _value(fd: Any, name: str) -> float:
    """The physical value of global parameter ``name`` in a fitted candidate."""
    q = [p.name for p in fd.cand.params].index(name)
    return float(fd.cand.params[q].to_phys(fd.fit.phi[q]))


def _estimated(specs: Sequence[Parameter], sol: Any) -> list[Parameter]:
    """The shared parameters at the joint solution with their standard errors."""
    jac = np.asarray(sol.jac, dtype=float)
    n_res, n_par = jac.shape
    redchi = float(2.0 * sol.cost) / max(n_res - n_par, 1)
    errs: list[float | None] = [None] * len(specs)
    # a parameter pinned at a bound gets no standard error (as :mod:`.estimates`)
    inside = [1e-3 < sol.x[j] < 1.0 - 1e-3 for j in range(len(specs))]
    try:
        jtj = jac.T @ jac
        if np.linalg.cond(jtj) < 1e14:
            cov = np.linalg.inv(jtj) * redchi
            errs = [float(np.sqrt(cov[j, j])) if inside[j] and cov[j, j] > 0 else None
                    for j in range(len(specs))]
    except np.linalg.LinAlgError:
        pass
    out = []
    for j, spec in enumerate(specs):
        e = errs[j]
        d = spec.dphys_dphi(float(sol.x[j]))
        out.append(spec.with_estimate(float(spec.to_phys(sol.x[j])),
                                      None if e is None else e * d))
    return out
