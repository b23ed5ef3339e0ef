"""The diagnosis result objects: JSON summary (one object per machine), before/after plots, and
the readable account (:func:`render`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.diagnose.estimates import bound_note
from shakerctl.analyses.diagnose.fit import Problem
from shakerctl.model.parameter import Parameter, correlations

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from shakerctl.model.fitted_toml import FittedModel, FittedSource

Arr = NDArray[np.float64]


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or not np.isfinite(a) or not np.isfinite(b) or b <= 0:
        return None
    return float(a / b)


@dataclass(frozen=True)
class CandidateResult:
    """One fitted model (the baseline or baseline + one effect) on one machine."""

    effect: str
    physics: str
    signature: str
    params: dict[str, float]  # the global parameters (catalogue names)
    estimates: tuple[Parameter, ...]  # global and per-angle, with stderr and bounds
    stroke_model: Arr  # exact model at the fitted parameters, per point
    accel_model: Arr
    stroke_rms_in: float
    accel_log_rms: float | None
    cv_stroke_rms_in: float
    cv_accel_log_rms: float | None
    chi2_stroke: float
    chi2_accel: float
    n_stroke: int
    n_accel: int
    n_params: int
    score: float
    stroke_span_in: float  # largest stroke change over the global parameter range (NaN: none)
    accel_log_span: float  # largest ln(accel) change over the global parameter range
    exact: bool = True  # metrics from the exact model (False: from the fitted surrogate)
    #: for a candidate that could be zoomed (constant-machine clearance): whether it was
    #: (``None``: not applicable; ``False``: it trailed the lead too far to be worth it)
    refined: bool | None = None
    #: numerical tolerance of ``score`` (the scatter the rounding of another machine causes)
    score_tol: float = 0.0
    #: -2 ln(prior odds) against the candidate, included in ``score``
    prior_penalty: float = 0.0
    #: parameters fitted again over their declared (physical) bounds after the fit over their
    #: range of interest ended at a bound of it
    widened: tuple[str, ...] = ()

    def metrics(self) -> dict[str, Any]:
        return {"stroke_rms_in": self.stroke_rms_in, "accel_log_rms": self.accel_log_rms,
                "cv_stroke_rms_in": self.cv_stroke_rms_in}

    @property
    def at_bound(self) -> list[str]:
        """The fitted parameters at a bound of their fitting range (per-angle ones with their
        angle): the data want a value the range does not allow."""
        return [e.label for e in self.estimates if e.at_bound]

    @property
    def correlations(self) -> dict[str, float]:
        """Correlations between the fitted global parameters (``"a|b"``, lmfit's correl)."""
        return correlations(self.estimates)

    def summary(self) -> dict[str, Any]:
        return {"effect": self.effect, "params": dict(self.params),
                "stderr": {e.name: e.stderr for e in self.estimates if e.group is None},
                "correlations": self.correlations, **self.metrics(),
                "score": self.score, "score_tolerance": self.score_tol,
                "at_bound": self.at_bound, "widened": list(self.widened)}


@dataclass(frozen=True)
class Decision:
    """The choice among the fitted candidates (``diagnose.core.decide``)."""

    best_effect: str  # effect name or "none"
    #: the candidates the data cannot separate from the best (the named one first)
    tied: tuple[str, ...]
    #: no score within its numerical tolerance of a threshold of the rule
    robust: bool


@dataclass(frozen=True)
class MachineDiagnosis:
    """Diagnosis of one machine: baseline, ranked candidates (best first), the choice."""

    machine: str
    problem: Problem
    baseline: CandidateResult
    candidates: tuple[CandidateResult, ...]
    best_effect: str  # effect name or "none"
    margin: float
    beam_damping_ratio: float
    decision: Decision
    #: model-free checks, floors and the verdict (:mod:`.checks`)
    checks: dict[str, Any] = field(default_factory=dict)

    @property
    def chosen(self) -> CandidateResult:
        """The model the diagnosis settles on (the baseline when ``best_effect == "none"``)."""
        for c in self.candidates:
            if c.effect == self.best_effect:
                return c
        return self.baseline

    def candidate(self, effect: str) -> CandidateResult:
        for c in self.candidates:
            if c.effect == effect:
                return c
        raise KeyError(effect)

    @property
    def gain(self) -> dict[str, float | None]:
        b, e = self.baseline, self.chosen
        return {"stroke_rms_ratio": _ratio(b.stroke_rms_in, e.stroke_rms_in),
                "accel_log_rms_ratio": _ratio(b.accel_log_rms, e.accel_log_rms),
                "cv_stroke_rms_ratio": _ratio(b.cv_stroke_rms_in, e.cv_stroke_rms_in)}

    @property
    def undecided(self) -> tuple[str, ...]:
        """Candidates the data cannot separate from the named one (the named one first)."""
        return self.decision.tied

    def fitted_model(self, source: FittedSource) -> FittedModel:
        """The chosen model as saved in a scenario's ``[fitted.MACHINE]`` table.

        The physical effects of the chosen candidate (``X`` and ``Y`` of
        ``X+Y+sensor_gain``; none for the baseline and ``sensor_gain``) with their parameters'
        values and standard errors, the reading-only acceleration gain where the model has one,
        the per-angle parameter, the beam damping ratio and the data file ``source``.
        """
        from shakerctl.effects import EFFECTS
        from shakerctl.model.fitted_toml import FittedModel, PerAngle
        from shakerctl.model.parameter import ACCEL_GAIN

        ch = self.chosen
        glob = {e.name: e for e in ch.estimates if e.group is None}

        def saved(par: Parameter) -> Parameter:
            """The declared parameter with the fitted value and standard error."""
            e = glob.get(par.name)
            return par.with_estimate(ch.params[par.name] if e is None else e.value,
                                     None if e is None else e.stderr)

        effects, estimates = [], {}
        for base in (n for n in self.best_effect.split("+") if n in EFFECTS):
            estimates[base] = {p.name: saved(p) for p in EFFECTS[base].parameters}
            effects.append(EFFECTS[base].from_params({k: e.value
                                                      for k, e in estimates[base].items()}))
        gain = saved(ACCEL_GAIN) if "accel_gain" in ch.params else None
        local = [e for e in ch.estimates if e.group is not None]
        per = None
        if local:
            errs = [e.stderr for e in local]
            known = [float(x) for x in errs if x is not None and np.isfinite(x)]
            per = PerAngle(local[0].name, tuple(float(e.group or 0.0) for e in local),
                           tuple(e.value for e in local),
                           tuple(known) if len(known) == len(errs) else None)
        return FittedModel(self.machine, self.best_effect, tuple(effects), estimates,
                           float(self.beam_damping_ratio), source, gain, per)

    def summary(self) -> dict[str, Any]:
        return {"best_effect": self.best_effect,
                "not_separable": [e for e in self.decision.tied if e != self.best_effect],
                "decision_robust": self.decision.robust,
                "baseline": self.baseline.metrics(),
                "candidates": [c.summary() for c in self.candidates], "gain": self.gain,
                "verdict": self.checks.get("verdict", {}).get("verdict"),
                "misfit": self.checks.get("verdict", {}).get("misfit", []),
                "verdict_test": self.checks.get("verdict", {}),
                "floor": self.checks.get("floor"),
                "model_free": self.checks.get("model_free"),
                "joint": self.checks.get("joint")}


@dataclass(frozen=True)
class Diagnosis:
    """What the simulation gets wrong in measured data, its cause, and the gain (per machine)."""

    data_path: str
    scenario_path: str
    machines: dict[str, MachineDiagnosis]

    def __getitem__(self, machine: str) -> MachineDiagnosis:
        return self.machines[machine]

    def summary(self) -> dict[str, Any]:
        """The JSON summary: one object per machine present."""
        return {m: d.summary() for m, d in self.machines.items()}

    def report(self) -> str:
        """A readable account (baseline errors, ranked causes, chosen model, gain)."""
        return render(self)

    def plot(self) -> Figure:
        """Residuals of the baseline and the chosen model, stroke and acceleration."""
        from matplotlib.figure import Figure

        rows = list(self.machines.values())
        fig = Figure(figsize=(10, 3.6 * len(rows)), layout="constrained")
        axs = fig.subplots(len(rows), 2, squeeze=False)
        for r, md in enumerate(rows):
            p = md.problem
            for c, (qty, has) in enumerate((("stroke", p.has_s), ("accel", p.has_a))):
                ax = axs[r][c]
                for res, style, lab in ((md.baseline, "o", "baseline"),
                                        (md.chosen, "s", f"chosen: {md.best_effect}")):
                    if qty == "stroke":
                        y = (p.stroke - res.stroke_model) / p.stroke_res
                    else:
                        y = np.log(p.accel / np.maximum(res.accel_model, 1e-9))
                    jitter = (0.0 if res is md.baseline else 4.0)
                    ax.plot(p.freq[has] + jitter, y[has], style, mfc="none" if
                            res is md.baseline else None, ms=5, label=lab)
                    if md.best_effect == "none":
                        break
                ax.axhline(0.0, color="k", lw=0.6)
                if qty == "stroke":
                    ax.axhspan(-1, 1, color="0.9", zorder=0)
                    ax.set_ylabel("stroke residual / (1/32 in)")
                else:
                    ax.set_ylabel("ln(measured / model) acceleration")
                ax.set_xlabel("crank speed, cpm")
                ax.set_title(f"{md.machine} machine: {qty}")
                ax.legend(fontsize=8)
        return fig


# --- the readable account ----------------------------------------------------------------

def _f(x: float | None, fmt: str = ".3g") -> str:
    return "n/a" if x is None or not np.isfinite(x) else format(x, fmt)


def _has_valve(prob: Problem) -> bool:
    """The readings were taken at valve angles (NaN where the machine has no valve)."""
    return bool(np.any(np.isfinite(prob.valve)))


def groups(prob: Problem) -> list[tuple[str, np.ndarray]]:
    """Point groups to look for systematic patterns in."""
    out: list[tuple[str, np.ndarray]] = []
    for f in np.unique(prob.freq):
        out.append((f"{f:g} cpm", prob.freq == f))
    for w in np.unique(prob.weight):
        out.append((f"{w:g} lb added", prob.weight == w))
    if _has_valve(prob):
        for a in np.unique(prob.valve):
            out.append((f"valve {a:g} deg", prob.valve == a))
    else:
        for k in np.unique(prob.spring):
            out.append((f"K = {k:g} lb/in", prob.spring == k))
    return out


def _baseline_lines(md: MachineDiagnosis) -> list[str]:
    p, b = md.problem, md.baseline
    hs, ha = p.has_s, p.has_a
    lines = ["What the baseline gets wrong"]
    if hs.any():
        r = p.stroke - b.stroke_model
        red = b.chi2_stroke / max(b.n_stroke, 1)
        verdict = ("systematic: far beyond the reading noise" if red > 4 else
                   "somewhat beyond the reading noise" if red > 1.5 else "within the reading noise")
        rel = b.stroke_rms_in / p.stroke_res
        lines.append(f"  stroke: rms {b.stroke_rms_in:.3f} in = {rel:.1f}"
                     f" x resolution (1/32 in); mean {np.mean(r[hs]):+.3f} in; "
                     f"chi2/n = {red:.1f} ({verdict}); "
                     f"{int(np.sum(np.abs(r[hs]) > 2 * p.sig_s))} of {int(hs.sum())} points "
                     f"beyond 2 sigma ({p.sig_s:.3f} in)")
        worst = []
        for name, m in groups(p):
            mm = m & hs
            if mm.sum() >= 2:
                mean = float(np.mean(r[mm]))
                z = mean / (p.sig_s / np.sqrt(mm.sum()))
                worst.append((abs(z), name, mean, int(mm.sum())))
        worst.sort(reverse=True)
        for z, name, mean, n in worst[:4]:
            if z > 3:
                lines.append(f"    {name}: measured - model = {mean:+.3f} in on average "
                             f"({n} points, {mean / p.stroke_res:+.1f} resolution, {z:.0f} sigma)")
        i = int(np.nanargmax(np.where(hs, np.abs(r), -1)))
        lines.append(f"    largest: {p.stroke[i]:.3f} in measured vs {b.stroke_model[i]:.3f} in "
                     f"model at {p.freq[i]:g} cpm, {p.weight[i]:g} lb"
                     + (f", valve {p.valve[i]:g} deg" if _has_valve(p) else
                        f", K = {p.spring[i]:g}"))
    if ha.any():
        lr = np.log(p.accel / np.maximum(b.accel_model, 1e-9))
        red = b.chi2_accel / max(b.n_accel, 1)
        verdict = ("systematic: far beyond the reading noise" if red > 4 else
                   "somewhat beyond the reading noise" if red > 1.5 else "within the reading noise")
        lines.append(f"  acceleration: measured/model median x{np.exp(np.median(lr[ha])):.2f} "
                     f"(range x{np.exp(lr[ha].min()):.2f} .. x{np.exp(lr[ha].max()):.2f}); "
                     f"rms ln-ratio {_f(b.accel_log_rms)}; chi2/n = {red:.1f} ({verdict}); "
                     f"resolution 0.25 g = {p.accel_res:g} in/s^2")
        worst = []
        for name, m in groups(p):
            mm = m & ha
            if mm.sum() >= 2:
                mean = float(np.mean(lr[mm]))
                z = mean / (np.sqrt(np.mean(p.sig_a[mm] ** 2)) / np.sqrt(mm.sum()))
                worst.append((abs(z), name, mean, int(mm.sum())))
        worst.sort(reverse=True)
        for z, name, mean, n in worst[:4]:
            if z > 3:
                lines.append(f"    {name}: measured/model x{np.exp(mean):.2f} on average "
                             f"({n} points, {z:.0f} sigma)")
    else:
        lines.append("  acceleration: not recorded")
    return lines


def _evidence(md: MachineDiagnosis, c: CandidateResult) -> list[str]:
    p, b = md.problem, md.baseline
    pro: list[str] = []
    con: list[str] = []
    if b.n_stroke:
        pro_s = f"stroke chi2 {b.chi2_stroke:.0f} -> {c.chi2_stroke:.0f}"
        (pro if c.chi2_stroke < 0.8 * b.chi2_stroke else con).append(pro_s)
    if b.n_accel:
        pro_a = f"acceleration chi2 {b.chi2_accel:.0f} -> {c.chi2_accel:.0f}"
        (pro if c.chi2_accel < 0.8 * b.chi2_accel else con).append(pro_a)
    if c.cv_stroke_rms_in > 1.05 * b.cv_stroke_rms_in:
        con.append(f"cross-validated stroke rms worse than the baseline's "
                   f"({c.cv_stroke_rms_in:.3f} vs {b.cv_stroke_rms_in:.3f} in)")
    elif c.cv_stroke_rms_in < 0.95 * b.cv_stroke_rms_in:
        pro.append(f"cross-validated stroke rms {b.cv_stroke_rms_in:.3f} -> "
                   f"{c.cv_stroke_rms_in:.3f} in")
    if np.isfinite(c.stroke_span_in):
        if c.stroke_span_in < p.stroke_res:
            con.append(f"over its whole range it changes no stroke by more than "
                       f"{c.stroke_span_in:.3f} in (< 1/32 in): the strokes cannot show it")
        if b.n_accel and c.accel_log_span < 0.05:
            con.append("over its whole range it changes accelerations by < 5 %")
        if not b.n_accel and "acceleration" in c.signature:
            con.append("it shows mainly in accelerations, which these data lack")
    for e in c.estimates:
        if e.group is None and e.at_bound:
            con.append(f"{e.name} at the edge of its range ({e.value:.4g})")
        if e.group is None and (e.stderr is None or e.stderr > 0.5 * abs(e.value)):
            con.append(f"{e.name} poorly determined (stderr {_f(e.stderr)})")
    lines = [f"      for: {'; '.join(pro) or '-'}", f"      against: {'; '.join(con) or '-'}"]
    if c.refined is False:
        lines.append("      (fitted on the whole-range table only: it trailed the lead by more "
                     "than the zoom window, so no zoomed refinement was spent on it)")
    return lines


def fit_report(c: CandidateResult) -> list[str]:
    """Parameters in the lmfit manner."""
    lines = [f"[[Model]] {c.effect}: {c.physics}", "[[Fit Statistics]]",
             f"    # fitted parameters = {c.n_params}, strokes = {c.n_stroke}, "
             f"accelerations = {c.n_accel}",
             f"    chi-square (resolution-normalised) = {c.chi2_stroke + c.chi2_accel:.1f}, "
             f"score = {c.score:.1f}", "[[Variables]]"]

    def line(e: Parameter) -> str:
        name = e.label
        err = "(stderr n/a)" if e.stderr is None else (
            f"+/- {e.stderr:.3g} ({100 * e.stderr / abs(e.value):.1f}%)" if e.value else
            f"+/- {e.stderr:.3g}")
        bound = " (at bound)" if e.at_bound else ""
        return f"    {name:<30} {e.value:11.5g} {err:<24} bounds [{e.min:g}, {e.max:g}]{bound}"

    lines += [line(e) for e in c.estimates] or ["    (no free parameters)"]
    pairs = sorted({tuple(sorted((e.label, k))): v for e in c.estimates
                    for k, v in e.correl.items() if abs(v) > 0.1}.items(),
                   key=lambda kv: -abs(kv[1]))
    if pairs:
        lines.append("[[Correlations]] (unreported correlations are < 0.100)")
        lines += [f"    C({a}, {b}) = {v:+.3f}" for (a, b), v in pairs[:12]]
    return lines


def render_machine(md: MachineDiagnosis) -> str:
    p = md.problem
    out = [f"== {md.machine} machine: {int(p.has_s.sum())} strokes, {int(p.has_a.sum())} "
           f"accelerations, structural beam damping ratio {md.beam_damping_ratio:g} ==", ""]
    out += _baseline_lines(md)
    out += ["", "Candidate causes (best first; score = resolution-floored -2 log-likelihood + "
            "BIC penalty; lower is better)"]
    b = md.baseline
    names = [(c.effect if c.exact else c.effect + "*") + ("~" if c.score_tol >= 0.5 else "")
             for c in md.candidates]
    w = max([18, *map(len, names)])
    out.append(f"  {'effect':<{w}} {'d-score':>8} {'stroke rms':>10} {'accel ln rms':>12} "
               f"{'cv stroke':>10}  params")
    out.append(f"  {'baseline':<{w}} {0.0:8.1f} {b.stroke_rms_in:10.3f} "
               f"{_f(b.accel_log_rms, '.3f'):>12} {b.cv_stroke_rms_in:10.3f}")
    for name, c in zip(names, md.candidates, strict=True):
        par = ", ".join(f"{k}={v:.4g}" for k, v in c.params.items()) or "(c2 per angle)"
        out.append(f"  {name:<{w}} {c.score - b.score:8.1f} {c.stroke_rms_in:10.3f} "
                   f"{_f(c.accel_log_rms, '.3f'):>12} {c.cv_stroke_rms_in:10.3f}  {par}")
        out += _evidence(md, c)
    tols = sorted({c.score_tol for c in md.candidates if c.score_tol >= 0.5})
    if tols:
        out.append(f"  ~ score reproducible to +/-{tols[-1]:g} only (impact models: chaotic "
                   "readings, medians over cycles; another machine's rounding moves them)")
    if not all(c.exact for c in md.candidates):
        out.append("  * metrics from the fitted table's interpolant (candidates that do not beat "
                   "the baseline are not re-evaluated with the exact steady state)")
    out.append("")
    if md.best_effect == "none":
        out.append(f"Diagnosis: none -- no candidate improves the score by more than "
                   f"{md.margin:g} (what its extra parameters and the reading noise explain).")
    else:
        out.append(f"Diagnosis: {md.best_effect} (score {md.chosen.score - b.score:+.1f} "
                   f"against the baseline)")
    und = md.undecided
    if len(und) > 1:
        out.append(f"  The data cannot separate {', '.join(und)}: their scores are within "
                   f"{md.margin:g} of the best; the simplest (fewest parameters) is named.")
    if not md.decision.robust:
        out.append("  Not robust: a score lies within its numerical tolerance (impact models: "
                   "chaotic readings) of a threshold of the rule; another machine's rounding "
                   "may name another of the candidates above.")
    ch = md.chosen
    red_s = ch.chi2_stroke / max(ch.n_stroke, 1)
    red_a = ch.chi2_accel / max(ch.n_accel, 1)
    if max(red_s, red_a if ch.n_accel else 0.0) > 2.0:
        out.append(f"  Remaining misfit of the chosen model: chi2/n = {red_s:.1f} (strokes), "
                   + (f"{red_a:.1f} (accelerations)" if ch.n_accel else "no accelerations")
                   + " against 1 for reading noise: it does not explain everything; "
                   "parameters at a bound mean the data want more than the range allows.")
    out += _verdict_lines(md)
    out.append("")
    out += fit_report(md.chosen)
    g = md.gain
    out += ["", "Gain (baseline / chosen model): "
            f"stroke rms x{_f(g['stroke_rms_ratio'])}, accel ln-rms "
            f"x{_f(g['accel_log_rms_ratio'])}, cross-validated stroke rms "
            f"x{_f(g['cv_stroke_rms_ratio'])}"]
    return "\n".join(out)


def _verdict_lines(md: MachineDiagnosis) -> list[str]:
    """The verdict, the floors and the model-free checks in words."""
    v, fl, mf = (md.checks.get(k) for k in ("verdict", "floor", "model_free"))
    if not v or not fl or not mf:
        return []
    out = [f"  Verdict: {v['verdict']} ({v['test']})."]
    for m in v["misfit"][:4]:
        out.append(f"    misfit: {m['reading']} at {m['group']} ({m['n_points']} points, "
                   f"{m['z']:+.1f} standard errors)")
    acc = fl["accel_log_rms"]
    out.append(f"  Floor (reading noise, repeated readings): stroke rms {fl['stroke_rms_in']:.3f} "
               "in" + (f", acceleration ln-rms {acc:.3f}" if acc is not None else ""))
    ar = mf["accel_ratio"]
    if ar["n_points"]:
        out.append(f"  Model-free: a / (w^2 s / 2) = {ar['min']:.2f} .. {ar['max']:.2f} "
                   f"(median {ar['median']:.2f}; at least 1 for a true reading); an "
                   f"acceleration gain is at most {ar['gain_upper_bound']:.2f}"
                   + (f", {mf['shared_gain_upper_bound']:.2f} for the chain shared by the "
                      "file's machines" if mf.get("shared_gain_upper_bound") is not None
                      else ""))
    jt = md.checks.get("joint")
    if jt:
        if jt["kept"]:
            out.append(f"  Joint with the file's other machines (one accelerometer chain): "
                       f"acceleration gain {jt['accel_gain']:.3g} for all; alone this machine "
                       f"names {jt['separate_best_effect']}"
                       + (f"; {jt['points_above_bound']} readings here are above what any "
                          "periodic motion gives at that gain" if jt["points_above_bound"]
                          else ""))
        else:
            out.append("  Joint with the file's other machines (one accelerometer chain): no "
                       f"gain error earns its place (alone this machine names "
                       f"{jt['separate_best_effect']})")
    ch = md.chosen
    if ch.widened:
        out.append(f"  Fitted again over wider ranges ({', '.join(ch.widened)}), at most to "
                   "each parameter's physical limit (its effect module's bounds).")
    note = bound_note(ch.estimates) if ch.effect == md.best_effect else None
    if note is not None:
        out.append("  " + note)
    return out


def render(diag: Diagnosis) -> str:
    head = [f"shakerctl diagnose: {diag.data_path} (scenario {diag.scenario_path})",
            "Residuals are weighed against the reading resolution: strokes 1/32 in, "
            "accelerations 0.25 g; cv = leave-one-frequency-out cross-validation.", ""]
    return "\n".join(head) + "\n\n".join(render_machine(m) for m in diag.machines.values())
