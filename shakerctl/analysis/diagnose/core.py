"""``diagnose()``: fit the baseline and every candidate, cross-validate, score, choose.

Score (lower is better), on residuals normalised by the measurement resolution
(:mod:`.fit`): for ``n_s`` strokes and ``n_a`` accelerations with chi-squares ``X_s, X_a``::

    score = n_s ln max(X_s / n_s, 1) + n_a ln max(X_a / n_a, 1) + k ln(n_s + n_a)

the Gaussian log-likelihood with an unknown noise level that cannot be *smaller* than the
resolution (a fit inside the noise earns nothing more), plus the BIC penalty for the ``k``
fitted parameters (per-angle damping included).  A candidate is named only if its score beats
the baseline's by more than :data:`MARGIN` (strong evidence on the BIC scale); otherwise the
diagnosis is ``none``.  Candidates within :data:`MARGIN` of the best are reported as not
separable by the data.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from shakerctl.analysis.diagnose.candidates import Candidate, Context, catalogue
from shakerctl.analysis.diagnose.fit import (
    Fit,
    Problem,
    Table,
    build_table,
    cross_validate,
    estimates,
    exact_predict,
    fit_candidate,
    make_problem,
    polish_exact,
    surrogate_predict,
)
from shakerctl.analysis.diagnose.result import CandidateResult, Diagnosis, MachineDiagnosis
from shakerctl.analysis.measured import MeasuredData, load_measured
from shakerctl.effects import EFFECTS
from shakerctl.errors import InputError
from shakerctl.model.scenario import Scenario, load_scenario

Arr = NDArray[np.float64]
MARGIN = 6.0  #: score difference counted as strong evidence
POLISH_ROUNDS = 0  #: exact refinement rounds (constant machine); 0: off, the 30 s budget
DEFAULT_BEAM_DAMPING_RATIO = 0.02  #: structural damping of the 2x4 beam when the scenario has 0


def _chi2(prob: Problem, s: Arr, a: Arr) -> tuple[float, float, int, int]:
    hs, ha = prob.has_s, prob.has_a
    rs = (prob.stroke[hs] - s[hs]) / prob.sig_s
    ra = (np.log(prob.accel[ha]) - np.log(np.maximum(a[ha], 1e-9))) / prob.sig_a[ha]
    return float(rs @ rs), float(ra @ ra), int(hs.sum()), int(ha.sum())


def score(chi2_s: float, chi2_a: float, n_s: int, n_a: int, k: int) -> float:
    """Resolution-floored log-likelihood plus BIC penalty (see the module docstring)."""
    out = 0.0
    if n_s:
        out += n_s * np.log(max(chi2_s / n_s, 1.0))
    if n_a:
        out += n_a * np.log(max(chi2_a / n_a, 1.0))
    return float(out + k * np.log(max(n_s + n_a, 1)))


def _sensitivity(cand: Candidate, tab: Table, prob: Problem, fit: Fit) -> tuple[float, float]:
    """Largest change of stroke (in) and ln(accel) over the parameter range at the fitted
    per-angle parameters (how visible the effect can be in each quantity)."""
    if not cand.params:
        return float("nan"), float("nan")
    idx = np.arange(prob.n)
    ds, da = 0.0, 0.0
    for q in range(cand.n_global):
        lo = fit.phi.copy()
        hi = fit.phi.copy()
        lo[q], hi[q] = 0.0, 1.0
        s0, a0 = surrogate_predict(tab, prob, idx, lo, fit.lnlocal)
        s1, a1 = surrogate_predict(tab, prob, idx, hi, fit.lnlocal)
        ds = max(ds, float(np.nanmax(np.abs(s1 - s0))))
        da = max(da, float(np.nanmax(np.abs(a1 - a0))))
    return ds, da


def _is_linear(cand: Candidate) -> bool:
    return cand.name not in EFFECTS or bool(EFFECTS[cand.name].linear)


@dataclass
class _Fitted:
    cand: Candidate
    tab: Table
    fit: Fit
    cv_s: float
    cv_lna: Arr


def _fit(cand: Candidate, prob: Problem, ctx: Context, cv: bool) -> _Fitted:
    tab = build_table(cand, prob, ctx)
    fit = fit_candidate(tab, prob)
    if not _is_linear(cand):
        for _ in range(POLISH_ROUNDS):
            new = polish_exact(cand, tab, prob, ctx, fit)
            done = new.cost > 0.98 * fit.cost
            fit = new
            if done:
                break
    if cv:
        cvr = cross_validate(tab, prob, fit)
        return _Fitted(cand, tab, fit, cvr.stroke_rms(prob), cvr.lna_pred)
    s, lna = surrogate_predict(tab, prob, np.arange(prob.n), fit.phi, fit.lnlocal)
    r = prob.stroke - s
    return _Fitted(cand, tab, fit, float(np.sqrt(np.mean(r[prob.has_s] ** 2))), lna)


def _result(fd: _Fitted, prob: Problem, ctx: Context, exact: bool) -> CandidateResult:
    """Metrics of a fitted candidate: with the exact model, or the surrogate (nonlinear
    candidates that are not chosen: the surrogate is the fitted table's interpolant)."""
    cand, tab, fit = fd.cand, fd.tab, fd.fit
    if exact:
        s, a = exact_predict(cand, prob, ctx, fit)
    else:
        s, lna = surrogate_predict(tab, prob, np.arange(prob.n), fit.phi, fit.lnlocal)
        a = np.exp(lna)
    x_s, x_a, n_s, n_a = _chi2(prob, s, a)
    k = cand.n_global + (int(np.isfinite(fit.lnlocal).sum()) if cand.local is not None else 0)
    hs, ha = prob.has_s, prob.has_a
    srms = float(np.sqrt(np.mean((prob.stroke[hs] - s[hs]) ** 2))) if n_s else float("nan")
    arms = (float(np.sqrt(np.mean(np.log(prob.accel[ha] / np.maximum(a[ha], 1e-9)) ** 2)))
            if n_a else None)
    cv_a = (float(np.sqrt(np.mean((np.log(prob.accel[ha]) - fd.cv_lna[ha]) ** 2)))
            if n_a else None)
    ests = estimates(tab, prob, fit)
    ds, da = _sensitivity(cand, tab, prob, fit)
    return CandidateResult(
        effect=cand.name, physics=cand.physics, signature=cand.signature,
        params={e.name: e.value for e in ests if e.group is None},
        estimates=tuple(ests), stroke_model=s, accel_model=a,
        stroke_rms_in=srms, accel_log_rms=arms, cv_stroke_rms_in=fd.cv_s, cv_accel_log_rms=cv_a,
        chi2_stroke=x_s, chi2_accel=x_a, n_stroke=n_s, n_accel=n_a, n_params=k,
        score=score(x_s, x_a, n_s, n_a, k), stroke_span_in=ds, accel_log_span=da, exact=exact)


def diagnose_machine(prob: Problem, scenario: Scenario, *, beam_damping_ratio: float,
                     effects: Sequence[str] | None = None, cv: bool = True) -> MachineDiagnosis:
    """Diagnose one machine's readings (see :func:`diagnose`)."""
    machine = scenario.machine(prob.machine)
    ctx = Context(dataclasses.replace(machine, beam_damping_ratio=beam_damping_ratio),
                  beam_damping_ratio, scenario.measurement)
    cands = catalogue(prob.machine)
    base = _result(_fit(cands[0], prob, ctx, cv), prob, ctx, exact=True)
    fitted: dict[str, _Fitted] = {}
    results = []
    unavailable = []
    for c in cands[1:]:
        if effects is not None and c.name not in effects:
            continue
        try:
            fitted[c.name] = _fit(c, prob, ctx, cv)
        except NotImplementedError:  # the fast nonlinear solver is not there (yet)
            unavailable.append(c.name)
            continue
        results.append(_result(fitted[c.name], prob, ctx, exact=_is_linear(c)))
    # ties (e.g. two models both inside the reading noise) go to the catalogue's order: the
    # physical effects before the sensor-gain alternative
    order = {c.name: i for i, c in enumerate(cands)}
    results.sort(key=lambda r: (round(r.score, 6), order[r.effect]))
    # the leading candidates are re-evaluated with the exact model before the choice
    for i, r in enumerate(results):
        if not r.exact and r.score < base.score:
            results[i] = _result(fitted[r.effect], prob, ctx, exact=True)
    results.sort(key=lambda r: (round(r.score, 6), order[r.effect]))
    best = "none"
    if results and results[0].score < base.score - MARGIN:
        best = results[0].effect
    return MachineDiagnosis(prob.machine, prob, base, tuple(results), best, MARGIN,
                            beam_damping_ratio, tuple(unavailable))


def diagnose(data: MeasuredData | str | Path, scenario: Scenario | str | Path | None = None,
             *, beam_damping_ratio: float | None = None,
             effects: Sequence[str] | None = None, cv: bool = True) -> Diagnosis:
    """Find what the baseline model gets wrong in measured data and name the cause.

    Parameters
    ----------
    data
        measured readings (:func:`shakerctl.analysis.measured.load_measured` or a path).
    scenario
        the machines and the measurement model (default: the embedded Kramer (1967) one).
    beam_damping_ratio
        structural damping of the beam in every model; default the scenario's, or
        :data:`DEFAULT_BEAM_DAMPING_RATIO` where the scenario has 0 (a few percent).
    effects
        restrict the candidates (default: every effect that applies to the machine).
    cv
        run leave-one-frequency-out cross-validation (otherwise ``cv_*`` are in-sample).
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    md = data if isinstance(data, MeasuredData) else load_measured(data)
    out: dict[str, MachineDiagnosis] = {}
    for name, mdata in md.machines.items():
        prob = make_problem(mdata, sc.measurement)
        if prob.n == 0 or not (prob.has_s.any() or prob.has_a.any()):
            raise InputError(f"no readings for the {name} machine", path=md.path)
        zeta = beam_damping_ratio
        if zeta is None:
            zeta = sc.machine(name).beam_damping_ratio or DEFAULT_BEAM_DAMPING_RATIO
        out[name] = diagnose_machine(prob, sc, beam_damping_ratio=zeta, effects=effects, cv=cv)
    return Diagnosis(md.path, str(sc.source), out)
