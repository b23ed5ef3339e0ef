"""``diagnose()``: fit the baseline and every candidate, cross-validate, score, choose.

Score (lower is better), on residuals normalised by the measurement resolution
(:mod:`.fit`): for ``n`` readings of one quantity with chi-square ``X``, the Gaussian
-2 log-likelihood maximised over a noise level ``sigma`` that cannot be *smaller* than the
resolution (``sigma = max(sigma_hat, sigma_res)``), up to a constant::

    L(X, n) = X                      (X <= n: the fit is inside the resolution)
    L(X, n) = n + n ln(X / n)        (X >  n: the noise level is estimated from the residuals)
    score   = L(X_s, n_s) + L(X_a, n_a) + k ln(n_s + n_a)

(continuous with a continuous slope at ``X = n``), plus the BIC penalty for the ``k`` fitted
parameters (per-angle damping included).  Below the resolution a better fit still counts, at
the known noise level; above it, misfit counts on the log scale, so a gross misfit of one
quantity does not swamp the other.  A candidate's ``prior_penalty`` (-2 ln of its prior odds;
only the sensor-gain alternative has one) is added.

The choice (:func:`decide`): the candidates that beat the baseline's score by more than
:data:`MARGIN` (strong evidence on the BIC scale) and come within :data:`MARGIN` of the best
score are not separable by the data; of those the *simplest* is named -- fewest fitted
parameters, then no prior penalty, then the catalogue's order -- so a choice between models the
data cannot separate is made by a rule, never by which score is lower by chance.  No candidate
beating the baseline by :data:`MARGIN`: ``none``.  Every score carries its numerical tolerance
(:data:`.candidates.SCORE_TOL_IMPACT` for the chaotic impact models, the scatter the rounding
of another machine causes); where a score lies within the tolerances of a threshold of the
rule, the decision is reported as not robust (``decision_robust: false``): another machine may
name another cause of the tied set.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.diagnose import checks
from shakerctl.analyses.diagnose.candidates import (
    Candidate,
    catalogue,
    pair,
)
from shakerctl.analyses.diagnose.context import Context
from shakerctl.analyses.diagnose.estimates import estimates
from shakerctl.analyses.diagnose.fit import (
    Fit,
    Problem,
    Table,
    build_table,
    cross_validate,
    exact_predict,
    fit_at,
    fit_candidate,
    surrogate_predict,
    zoom,
)
from shakerctl.analyses.diagnose.polish import best_gain, polish
from shakerctl.analyses.diagnose.result import (
    CandidateResult,
    Decision,
    MachineDiagnosis,
    groups,
)
from shakerctl.analyses.diagnose.scope import skipped
from shakerctl.effects import EFFECTS
from shakerctl.effects.base import declared_parameters
from shakerctl.model.parameter import Parameter
from shakerctl.model.scenario import Scenario

Arr = NDArray[np.float64]
MARGIN = 6.0  #: score difference counted as strong evidence
#: zoomed-table refinements of a nonlinear candidate without per-angle parameters (constant
#: machine), each box +-1 node of the previous table: see :func:`_refine`
MAX_ZOOMS = 5
#: a zoomable candidate (and its combination with the gain) is refined only if, after the
#: whole-range fit, its score trails the lead by less than this ("very strong" evidence
#: against it on the 2 ln B scale of Kass & Raftery (1995) is > 10): five tables are not
#: spent on a candidate the data already reject
#: forward selection: the leading effect is paired with at most this many others
PAIR_SECONDS = 3
ZOOM_WINDOW = 10.0
#: times the best model is fitted again with the parameters at an end of their range moved out
#: (:func:`widened`; the named model may change after a widening)
MAX_WIDEN = 4
DEFAULT_BEAM_DAMPING_RATIO = 0.02  #: structural damping of the 2x4 beam when the scenario has 0


def _chi2(prob: Problem, s: Arr, a: Arr) -> tuple[float, float, int, int]:
    hs, ha = prob.has_s, prob.has_a
    rs = (prob.stroke[hs] - s[hs]) / prob.sig_s
    ra = (np.log(prob.accel[ha]) - np.log(np.maximum(a[ha], 1e-9))) / prob.sig_a[ha]
    return float(rs @ rs), float(ra @ ra), int(hs.sum()), int(ha.sum())


def _floored_nll(chi2: float, n: int) -> float:
    """-2 log-likelihood with ``sigma >= resolution`` (see the module docstring)."""
    if n == 0:
        return 0.0
    if chi2 <= n:
        return float(chi2)
    return float(n * (1.0 + np.log(chi2 / n)))


def score(chi2_s: float, chi2_a: float, n_s: int, n_a: int, k: int) -> float:
    """Resolution-floored -2 log-likelihood plus BIC penalty (see the module docstring)."""
    return (_floored_nll(chi2_s, n_s) + _floored_nll(chi2_a, n_a)
            + k * float(np.log(max(n_s + n_a, 1))))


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


@dataclass
class _Fitted:
    cand: Candidate
    tab: Table  # the finest table (zoomed on the fit, or the whole-range one)
    coarse: Table  # the whole-range table
    fit: Fit
    cv_s: float
    cv_lna: Arr
    exact: tuple[Arr, Arr] | None = None  # exact predictions at the fit, where computed
    refined: bool = False  # zoomed (:func:`_refine`)


def _exact_metrics(fd: _Fitted) -> bool:
    """Metrics from the exact model: linear candidates (exact and cheap), and nonlinear ones
    whose exact predictions are at hand; the others from their table's interpolant."""
    return not fd.cand.nonlinear or fd.exact is not None


def _zoomable(cand: Candidate) -> bool:
    """Nonlinear candidates without per-angle parameters (constant-machine clearance)."""
    return cand.nonlinear and cand.local is None and cand.n_global > 0


def _refine(fd: _Fitted, prob: Problem, ctx: Context) -> _Fitted:
    """Zoom the table on the fit (:func:`.fit.zoom`) :data:`MAX_ZOOMS` times, each box +-1 node
    of the previous table (so 2/3 as wide), and keep the stage whose fit is best *on the exact
    model*.

    The impact readings of a clearance model are rough functions of gap and contact stiffness
    (some peak accelerations change by 10-20 % for an 8 % change of the stiffness, as the
    contact sequence changes): the exact chi-square has a narrow global minimum and a valley of
    local ones along the gap/stiffness trade-off.  A local search on the exact model (tried: a
    compass search) settles in the valley; the zoomed tables' interpolants are searched
    globally inside each box but can be off, so every stage is checked exactly (on the
    thesis's test grid a stage can be worse than the one before and a later one reach the
    global minimum: no early stop).  The best stage is then polished on the exact model
    (:func:`.polish.polish`).
    """
    cand, tab, fit, pred = fd.cand, fd.tab, fd.fit, fd.exact
    assert pred is not None  # _fit evaluates zoomable candidates exactly
    best = (tab, fit, pred)
    best_chi = _chi2_total(prob, *pred)
    for _ in range(MAX_ZOOMS):
        tab, fit = zoom(cand, tab, prob, ctx, fit, 1.0)
        pred = exact_predict(cand, prob, ctx, fit)
        chi = _chi2_total(prob, *pred)
        if chi < best_chi:
            best, best_chi = (tab, fit, pred), chi
    # the valley floor in stiffness is narrower than the last table's nodes: polish exactly
    fit, pred = polish(cand, best[0], prob, ctx, best[1], best[2],
                       lambda s, a: _chi2_total(prob, s, a))
    return dataclasses.replace(_in_sample(cand, best[0], fd.coarse, fit, prob, pred),
                               refined=True)


def _from_base(fd: _Fitted, base_fd: _Fitted, prob: Problem, ctx: Context) -> _Fitted:
    """A refined combination ``effect+sensor_gain`` started again at its effect's refined fit
    with the least-squares gain, and polished from there, if that fits better.

    The combination holds its effect (at that gain), so its fit can be no worse; its own zoom
    may settle in another valley of the impact readings' chi-square (measured on a hidden
    -clearance dataset: 22 worse than the effect alone), which would make its score depend on
    where the search happened to land.
    """
    assert fd.exact is not None and base_fd.exact is not None
    spec = fd.cand.params[-1]
    s, a = base_fd.exact
    gain = best_gain(prob, a, spec.min, spec.max)
    pred = (s, a * gain)
    chi = _chi2_total(prob, *pred)
    if chi >= _chi2_total(prob, *fd.exact):
        return fd
    start = fit_at(fd.coarse, prob, np.append(base_fd.fit.phi, spec.to_phi(gain)), chi)
    fit, pred = polish(fd.cand, fd.tab, prob, ctx, start, pred,
                       lambda s, a: _chi2_total(prob, s, a))
    fit = fit_at(fd.coarse, prob, fit.phi, fit.cost)
    return dataclasses.replace(_in_sample(fd.cand, fd.coarse, fd.coarse, fit, prob, pred),
                               refined=True)


def _chi2_total(prob: Problem, s: Arr, a: Arr) -> float:
    x_s, x_a, _, _ = _chi2(prob, s, a)
    return x_s + x_a


def _fit(cand: Candidate, prob: Problem, ctx: Context,
         tables: Mapping[str, Table] | None = None) -> _Fitted:
    """The candidate fitted on its whole-range table (no cross-validation yet); a zoomable
    one also evaluated exactly at the fit (it is scored exactly, before and after a zoom).
    ``tables``: whole-range tables already built on the same test grid (they do not depend
    on the readings)."""
    # a table is reused only for the candidate it was built for (not for a widened one)
    tab = (tables[cand.name] if tables and cand.name in tables
           and tables[cand.name].cand.params == cand.params else build_table(cand, prob, ctx))
    fit = fit_candidate(tab, prob)
    exact = exact_predict(cand, prob, ctx, fit) if _zoomable(cand) else None
    return _in_sample(cand, tab, tab, fit, prob, exact)


def _in_sample(cand: Candidate, tab: Table, coarse: Table, fit: Fit, prob: Problem,
               exact: tuple[Arr, Arr] | None) -> _Fitted:
    s, lna = surrogate_predict(tab, prob, np.arange(prob.n), fit.phi, fit.lnlocal)
    r = prob.stroke - s
    return _Fitted(cand, tab, coarse, fit, float(np.sqrt(np.mean(r[prob.has_s] ** 2))), lna,
                   exact)


def _cross_validated(fd: _Fitted, prob: Problem) -> _Fitted:
    cvr = cross_validate(fd.tab, prob, fd.fit)
    return dataclasses.replace(fd, cv_s=cvr.stroke_rms(prob), cv_lna=cvr.lna_pred)


def _result(fd: _Fitted, prob: Problem, ctx: Context, exact: bool) -> CandidateResult:
    """Metrics of a fitted candidate: with the exact model, or the surrogate (nonlinear
    candidates that are not chosen: the surrogate is the fitted table's interpolant)."""
    cand, tab, fit = fd.cand, fd.tab, fd.fit
    if exact and fd.exact is not None:
        s, a = fd.exact
    elif exact:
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
    ds, da = _sensitivity(cand, fd.coarse, prob, fit)
    return CandidateResult(
        effect=cand.name, physics=cand.physics, signature=cand.signature,
        params={e.name: e.value for e in ests if e.group is None},
        estimates=tuple(ests), stroke_model=s, accel_model=a,
        stroke_rms_in=srms, accel_log_rms=arms, cv_stroke_rms_in=fd.cv_s, cv_accel_log_rms=cv_a,
        chi2_stroke=x_s, chi2_accel=x_a, n_stroke=n_s, n_accel=n_a, n_params=k,
        score=score(x_s, x_a, n_s, n_a, k) + cand.prior_penalty, stroke_span_in=ds,
        accel_log_span=da, exact=exact, refined=fd.refined if _zoomable(cand) else None,
        score_tol=cand.score_tol, prior_penalty=cand.prior_penalty)


def result_at(fd: _Fitted, prob: Problem, ctx: Context, fit: Fit,
              fixed: Sequence[Parameter] = ()) -> CandidateResult:
    """A fitted candidate's metrics, exact, at parameters ``fit`` found outside its own fit
    (a joint fit of shared hardware, :mod:`.shared`), the estimates ``fixed`` (the shared
    parameters, with their joint standard errors) in place of the machine's own; the
    cross-validated metrics stay those of the machine's own fit."""
    at = dataclasses.replace(fd, tab=fd.coarse, fit=fit, exact=None)
    r = _result(at, prob, ctx, exact=True)
    by = {p.name: p for p in fixed}
    ests = tuple(by.get(e.name, e) if e.group is None else e for e in r.estimates)
    return dataclasses.replace(r, estimates=ests,
                               params={**r.params, **{p.name: p.value for p in fixed}})


def diagnose_machine(prob: Problem, scenario: Scenario, *, beam_damping_ratio: float,
                     effects: Sequence[str] | None = None, cv: bool = True) -> MachineDiagnosis:
    """Diagnose one machine's readings (see :func:`diagnose`)."""
    return _diagnose_machine(prob, scenario, beam_damping_ratio, effects, cv)[0]


def _diagnose_machine(prob: Problem, scenario: Scenario, beam_damping_ratio: float,
                      effects: Sequence[str] | None, cv: bool,
                      tables: Mapping[str, Table] | None = None, physical_only: bool = False
                      ) -> tuple[MachineDiagnosis, dict[str, _Fitted]]:
    """:func:`diagnose_machine` and the fitted candidates (the baseline under its name), whose
    whole-range tables a second pass on the same test grid reuses (``tables``);
    ``physical_only``: without the acceleration-gain candidates (a gain fixed outside)."""
    machine = scenario.machine(prob.machine)
    ctx = Context(machine.with_beam_damping_ratio(beam_damping_ratio), beam_damping_ratio,
                  scenario.measurement)
    # a gain candidate fits at most up to the readings' own bound (:mod:`.checks`)
    ratio = checks.accel_ratio(prob)
    left_out = skipped(machine.network, prob, ratio["gain_upper_bound"])
    cands = catalogue(prob.machine, prob.has_valve, ratio["gain_upper_bound"], left_out)
    if physical_only:
        cands = tuple(c for c in cands if c.base is None and c.name != "sensor_gain")
    base_fd = _fit(cands[0], prob, ctx, tables)
    base = _result(_cross_validated(base_fd, prob) if cv else base_fd, prob, ctx, exact=True)
    fitted = {c.name: _fit(c, prob, ctx, tables) for c in cands[1:]
              if effects is None or c.name in effects}
    pre = {n: _result(fd, prob, ctx, exact=_exact_metrics(fd)) for n, fd in fitted.items()}
    for c in _pairs(cands, pre, base.score, effects):
        fitted[c.name] = _fit(c, prob, ctx, tables)
        pre[c.name] = _result(fitted[c.name], prob, ctx, exact=_exact_metrics(fitted[c.name]))
    cands = cands + tuple(fd.cand for n, fd in fitted.items() if n not in
                          {c.name for c in cands})
    # the zoom (5 tables) is spent on the candidates that lead, or trail the lead by less than
    # ZOOM_WINDOW, after the whole-range fit (zoomable ones scored exactly, as after the zoom)
    lead = min([r.score for r in pre.values()] + [base.score])
    # an effect and its combination with the gain are refined together (the combination's
    # extra parameter absorbs part of the whole-range table's error, so it can lead the
    # effect alone before the zoom and trail it after)
    near = {fd.cand.effect for n, fd in fitted.items()
            if _zoomable(fd.cand) and pre[n].score <= lead + ZOOM_WINDOW}
    for n, fd in fitted.items():
        if _zoomable(fd.cand) and fd.cand.effect in near:
            fitted[n] = _refine(fd, prob, ctx)
    for n, fd in fitted.items():
        nested = fitted.get(fd.cand.base.name) if fd.cand.base is not None else None
        if fd.refined and nested is not None and nested.refined:
            fitted[n] = _from_base(fd, nested, prob, ctx)
    if cv:
        fitted = {n: _cross_validated(fd, prob) for n, fd in fitted.items()}
    results = [_result(fd, prob, ctx, exact=_exact_metrics(fd)) for fd in fitted.values()]
    order = {c.name: i for i, c in enumerate(cands)}
    results.sort(key=lambda r: (r.score, order[r.effect]))
    # the leading candidates are re-evaluated with the exact model before the choice
    for i, r in enumerate(results):
        if not r.exact and r.score < base.score:
            results[i] = _result(fitted[r.effect], prob, ctx, exact=True)
    results.sort(key=lambda r: (r.score, order[r.effect]))
    dec = decide(base, results, [c.name for c in cands])
    # a best model at an end of a parameter's range is fitted again over a wider range, and so
    # are the simpler models nested in it that are at an end of the same parameter's
    for _ in range(MAX_WIDEN):
        best = next((r for r in results if r.effect == dec.best_effect), None)
        if best is None:
            break
        pinned = _pinned(best)
        names = {e.name for e in best.estimates if e.group is None}
        targets = [best.effect] + [
            r.effect for r in results if r.effect != best.effect and pinned & _pinned(r)
            and {e.name for e in r.estimates if e.group is None} <= names]
        changed = False
        for name in targets:
            new = _widen(name, results, fitted, prob, ctx, cv)
            if new is not None:
                fitted[new[0].cand.name] = new[0]
                results = [new[1] if r.effect == new[1].effect else r for r in results]
                changed = True
        if not changed:
            break
        results.sort(key=lambda r: (r.score, order[r.effect]))
        dec = decide(base, results, [c.name for c in cands])
    md = MachineDiagnosis(prob.machine, prob, base, tuple(results), dec.best_effect, MARGIN,
                          beam_damping_ratio, dec, skipped=left_out)
    closed = machine.valve.closed_deg if machine.valve is not None else None
    ch = md.chosen
    md = dataclasses.replace(md, checks={
        "model_free": {"accel_ratio": ratio},
        "floor": checks.floor(prob, closed),
        "verdict": checks.verdict(prob, ch.stroke_model, ch.accel_model, groups(prob))})
    return md, {**fitted, cands[0].name: base_fd}


def widened(cand: Candidate, sides: Mapping[str, str]) -> Candidate:
    """The candidate with each global parameter of ``sides`` (name -> ``"min"`` or ``"max"``,
    the end of its range it was fitted at) fitted over a wider range: that end moved out by
    half the range's span (log or linear, as the parameter is fitted), at most to the
    parameter's declared bound in its effect module (the physical limit), with the start
    table's nodes kept as dense."""
    declared = declared_parameters()

    def wider(p: Parameter) -> Parameter:
        d = declared.get(p.name)
        if p.name not in sides or d is None:
            return p
        fwd, inv = ((np.log, np.exp) if p.log else (lambda v: v, lambda v: v))
        a, b = float(fwd(p.min)), float(fwd(p.max))
        half = 0.5 * (b - a)
        lo = max(d.min, float(inv(a - half))) if sides[p.name] == "min" else p.min
        hi = min(d.max, float(inv(b + half))) if sides[p.name] == "max" else p.max
        nodes = int(np.ceil(p.nodes * (float(fwd(hi)) - float(fwd(lo))) / (b - a) - 1e-9))
        return dataclasses.replace(p, min=lo, max=hi, interest=(lo, hi), nodes=nodes)

    base = None if cand.base is None else widened(cand.base, sides)
    return dataclasses.replace(cand, params=tuple(wider(p) for p in cand.params), base=base)


def _pinned(r: CandidateResult) -> set[str]:
    """The global parameters of a fitted candidate at an end of their range."""
    return {e.name for e in r.estimates if e.group is None and e.at_bound}


def _widen(best: str, results: Sequence[CandidateResult], fitted: Mapping[str, _Fitted],
           prob: Problem, ctx: Context, cv: bool) -> tuple[_Fitted, CandidateResult] | None:
    """The best model fitted again with its parameters at an end of their fitted range moved
    out (:func:`widened`); None when none is at an end that can move (the declared bound
    reached) or the wider fit does not score better (the result then records the attempt)."""
    r = next((r for r in results if r.effect == best), None)
    if r is None:
        return None
    declared = declared_parameters()
    cur = {p.name: p for p in fitted[best].cand.params}
    sides: dict[str, str] = {}
    for e in r.estimates:
        if e.group is not None or not e.at_bound or e.name not in cur or e.name not in declared:
            continue
        p, d = cur[e.name], declared[e.name]
        side = "min" if abs(e.value - p.min) <= abs(e.value - p.max) else "max"
        if (side == "min" and d.min < p.min) or (side == "max" and d.max > p.max):
            sides[e.name] = side
    if not sides:
        return None
    fd = _fit(widened(fitted[best].cand, sides), prob, ctx)
    if _zoomable(fd.cand):
        fd = _refine(fd, prob, ctx)
    if cv:
        fd = _cross_validated(fd, prob)
    new = _result(fd, prob, ctx, exact=True)
    names = tuple(dict.fromkeys((*r.widened, *sides)))
    if new.score < r.score:
        return fd, dataclasses.replace(new, widened=names)
    return None if r.widened == names else (fitted[best], dataclasses.replace(r, widened=names))


def _pairs(cands: Sequence[Candidate], pre: Mapping[str, CandidateResult], base_score: float,
           effects: Sequence[str] | None) -> list[Candidate]:
    """Forward selection's second step: the leading single physical effect joined by each of
    the :data:`PAIR_SECONDS` best others that act on another element and beat the baseline
    (each pair is then scored with its extra parameters' penalty like any candidate).  Pairs
    of linear effects only: a pair's table is the product of its effects' nodes, which a
    nonlinear effect makes too costly.  With ``effects`` given, exactly the pairs it names."""
    by = {c.name: c for c in cands}
    single = [n for n in pre if n in EFFECTS and n in by]
    if effects is not None:
        named = [n.split("+") for n in effects if n not in by and "+" in n]
        return [pair(by[a], by[b]) for a, b in named if a in by and b in by]
    linear = sorted((n for n in single if not by[n].nonlinear and pre[n].score < base_score),
                    key=lambda n: (pre[n].score, n))
    if not linear or min(pre[n].score for n in single) < pre[linear[0]].score:
        return []  # a nonlinear effect leads: no pair
    lead = linear[0]
    seconds = [n for n in linear[1:] if EFFECTS[n].slot != EFFECTS[lead].slot][:PAIR_SECONDS]
    return [pair(by[lead], by[n]) for n in seconds]


def decide(base: CandidateResult, results: Sequence[CandidateResult],
           catalogue_order: Sequence[str], margin: float = MARGIN) -> Decision:
    """The named cause, the candidates the data cannot separate from it, and whether the
    choice is robust to the scores' numerical tolerance (see the module docstring).

    Parameters
    ----------
    base
        the fitted baseline.
    results
        the fitted candidates (any order).
    catalogue_order
        candidate names in the catalogue's order (the last tie rule).
    margin
        the score difference counted as strong evidence.

    Returns
    -------
    Decision
        ``best_effect`` (``"none"`` if no candidate beats the baseline by ``margin``),
        ``tied`` (the candidates not separable from the best, the named one first) and
        ``robust``.
    """
    if not results:
        return Decision("none", (), True)
    top = min(r.score for r in results)
    rank = {n: i for i, n in enumerate(catalogue_order)}
    tied = sorted((r for r in results
                   if r.score < base.score - margin and r.score <= top + margin),
                  key=lambda r: (r.n_params, r.prior_penalty, rank[r.effect]))
    best = tied[0].effect if tied else "none"
    # the best score is uncertain by the tolerance of the candidates that may hold it
    top_tol = max(r.score_tol for r in results if r.score <= top + r.score_tol)
    robust = all(abs(r.score - (base.score - margin)) > r.score_tol + base.score_tol
                 and (r.score <= top or abs(r.score - (top + margin)) > r.score_tol + top_tol)
                 for r in results)
    return Decision(best, tuple(r.effect for r in tied), robust)
