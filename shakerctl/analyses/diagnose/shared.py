"""Shared hardware: an effect on a piece the file's machines share takes one value on all.

A scenario's ``[diagnose] shared`` names the hardware roles the machines of a measured file
have in common (:data:`shakerctl.effects.base.ROLES`; the thesis's machines share the
accelerometer chain, the beam and its blocks, the tractor hitch and the crank).  Where a
machine's named model holds an effect on a shared role, that effect is one piece of hardware
on every machine sharing the role: its global parameters are fitted jointly over the machines
that name it and the others' own candidates with it (the effect with a gain where the other's
named model has a gain of its own): one value for every machine, the machines' other
parameters (another effect of a pair, the gain, the per-angle damping) their own.  The joint
least squares runs on each machine's whole-range table of that model (the surrogate of
:mod:`.fit`); every machine's model is then evaluated exactly at the joint values and scored
as any candidate.

The shared hypothesis holds unless the data reject it: the joint models' scores, with the
shared parameters' BIC penalty counted once over all the machines' readings, against the
machines' own fits::

    J_shared   = sum_m S_m(theta*) - n_e sum_m ln N_m + n_e ln(sum_m N_m)
    J_separate = sum_m S_m(theta_m)
    kept       = J_shared < J_separate + MARGIN

(``n_e`` the effect's parameters, ``N_m`` a machine's readings, ``S_m`` the machine's named
model's score, or its candidate with the effect).  Kept, every machine of the joint fit names
the model with the effect at the joint values and their standard errors (a machine that did
not name it alone now does); rejected, each machine keeps its own and the diagnosis says that
the shared hypothesis fails for that effect.  A decision within the scores' numerical
tolerance of the threshold is reported as not robust.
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
from shakerctl.analyses.diagnose.result import (
    CandidateResult,
    Decision,
    MachineDiagnosis,
    groups,
)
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
    named_by: tuple[str, ...]  #: the machines whose own diagnosis names the effect
    params: tuple[Parameter, ...]  #: the joint values, with standard errors
    separate: Mapping[str, Mapping[str, float]]  #: each machine's own values
    joint_score: float
    separate_score: float
    kept: bool
    robust: bool

    def summary(self) -> dict[str, Any]:
        return {"role": self.role, "effect": self.effect, "machines": list(self.machines),
                "named_by": list(self.named_by),
                "hypothesis": "kept" if self.kept else "contradicted",
                "params": {p.name: p.value for p in self.params},
                "stderr": {p.name: p.stderr for p in self.params},
                "separate_params": {m: dict(v) for m, v in self.separate.items()},
                "joint_score": self.joint_score, "separate_score": self.separate_score,
                "decision_robust": self.robust}


def share_hardware(out: Mapping[str, MachineDiagnosis], passes: Mapping[str, MachinePass],
                   contexts: Mapping[str, Context], roles: Sequence[str], margin: float
                   ) -> dict[str, MachineDiagnosis]:
    """The machines' diagnoses with every effect on a shared role that one of them names
    fitted jointly to every machine that has a candidate with it (see the module docstring);
    ``checks["shared"]`` of each machine lists the joint fits it takes part in."""
    from shakerctl.analyses.diagnose.core import result_at

    new = dict(out)
    for name, cls in EFFECTS.items():
        if cls.role() not in roles:
            continue
        named = [m for m, d in out.items()
                 if name in d.best_effect.split("+") and passes[m].named(d) is not None]
        if not named:
            continue
        fd_of = {m: passes[m].named(out[m]) for m in named}
        for m, d in out.items():  # the others, with their own candidate of the effect
            fd = passes[m].fitted.get(_joining(name, d, passes[m]))
            if m not in fd_of and fd is not None:
                fd_of[m] = fd
        if len(fd_of) < 2:
            continue
        ms = tuple(m for m in out if m in fd_of)
        fds = [fd_of[m] for m in ms]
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
        fit = SharedFit(cls.role(), name, ms, tuple(named), params,
                        {m: {k: _value(fd_of[m], k) for k in shared_names} for m in ms},
                        joint, separate, kept, abs(joint - separate - margin) > tol)
        for m in ms:
            d = new[m]
            info = [*d.checks.get("shared", []), fit.summary()]
            if kept:
                d = _with_result(d, results[m], fit.robust)
            new[m] = dataclasses.replace(d, checks={**d.checks, "shared": info})
    return new


def _joining(effect: str, md: MachineDiagnosis, ps: MachinePass) -> str:
    """The candidate of a machine that does not name ``effect`` that carries it: the effect
    with a gain where the machine's named model has one of its own, else the effect alone
    (at a joint gain the readings are already divided by it)."""
    own_gain = ps.gain is None and "sensor_gain" in md.best_effect.split("+")
    with_gain = f"{effect}+sensor_gain"
    return with_gain if own_gain and with_gain in ps.fitted else effect


def _named_as(r: CandidateResult, gain: float | None) -> CandidateResult:
    """The joint result as the machine's named model carries it: at a joint gain, with the
    gain (:meth:`.result.CandidateResult.with_gain`)."""
    from shakerctl.analyses.diagnose.candidates import SENSOR_PRIOR_PENALTY

    return r if gain is None else r.with_gain(gain, SENSOR_PRIOR_PENALTY)


def _with_result(md: MachineDiagnosis, r: CandidateResult, robust: bool) -> MachineDiagnosis:
    """The machine's diagnosis with the joint model as its named one (its own named model's
    result replaced, or the candidate that carries the shared effect named instead), the
    verdict judged again on it."""
    if r.effect == md.best_effect:
        r = dataclasses.replace(r, widened=md.chosen.widened)
        dec = md.decision
    else:  # the shared piece's effect, which this machine alone did not name
        dec = Decision(r.effect, (r.effect,), md.decision.robust and robust)
    cands = tuple(r if c.effect == r.effect else c for c in md.candidates)
    if r.effect not in {c.effect for c in md.candidates}:
        cands = (*cands, r)
    verdict = checks.verdict(md.problem, r.stroke_model, r.accel_model, groups(md.problem))
    return dataclasses.replace(md, candidates=cands, best_effect=dec.best_effect, decision=dec,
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
