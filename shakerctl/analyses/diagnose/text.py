"""The diagnosis's readable account (``shakerctl diagnose`` without ``--json``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.diagnose.estimates import bound_note, rounded
from shakerctl.analyses.diagnose.fit import Problem
from shakerctl.analyses.diagnose.result import groups, valve_readings

if TYPE_CHECKING:
    from shakerctl.analyses.diagnose.result import CandidateResult, Diagnosis, MachineDiagnosis
    from shakerctl.model.parameter import Parameter

Arr = NDArray[np.float64]


def _f(x: float | None, fmt: str = ".3g") -> str:
    return "n/a" if x is None or not np.isfinite(x) else format(x, fmt)


def _worst_groups(p: Problem, resid: Arr, has: NDArray[np.bool_], sd: Arr
                  ) -> list[tuple[float, str, float, int]]:
    """The four point groups whose mean residual is most standard errors from zero:
    ``(|z|, group, mean, points)``, largest first (groups of two or more readings)."""
    worst = []
    for name, m in groups(p):
        mm = m & has
        if mm.sum() >= 2:
            mean = float(np.mean(resid[mm]))
            z = mean / (np.sqrt(np.mean(sd[mm] ** 2)) / np.sqrt(mm.sum()))
            worst.append((abs(z), name, mean, int(mm.sum())))
    worst.sort(reverse=True)
    return worst[:4]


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
        for z, name, mean, n in _worst_groups(p, r, hs, np.full(p.n, p.sig_s)):
            if z > 3:
                lines.append(f"    {name}: measured - model = {mean:+.3f} in on average "
                             f"({n} points, {mean / p.stroke_res:+.1f} resolution, {z:.0f} sigma)")
        i = int(np.nanargmax(np.where(hs, np.abs(r), -1)))
        lines.append(f"    largest: {p.stroke[i]:.3f} in measured vs {b.stroke_model[i]:.3f} in "
                     f"model at {p.freq[i]:g} cpm, {p.weight[i]:g} lb"
                     + (f", valve {p.valve[i]:g} deg" if valve_readings(p) else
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
        for z, name, mean, n in _worst_groups(p, lr, ha, p.sig_a):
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
        value = rounded(e.value, e.stderr)
        if e.stderr is not None and e.value and e.stderr < abs(e.value):
            value += f" ({100 * e.stderr / abs(e.value):.1f}%)"
        bound = " (at bound)" if e.at_bound else ""
        return f"    {e.label:<30} {value:<30} bounds [{e.min:g}, {e.max:g}]{bound}"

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
    for name, why in md.skipped.items():
        out.append(f"  not tried: {name} ({why})")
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
                   f"(median {ar['median']:.2f}; at least 8/pi^2 = {ar['periodic_min']:.2f} "
                   "for any periodic motion read without error, 1 for a sinusoid); an "
                   f"acceleration gain is at most {ar['gain_upper_bound']:.2f}"
                   + (f", {mf['shared_gain_upper_bound']:.2f} for the chain shared by the "
                      "file's machines" if mf.get("shared_gain_upper_bound") is not None
                      else ""))
    jt = md.checks.get("joint")
    if jt:
        if jt["hypothesis"] == "contradicted":
            bounds = jt["gain_upper_bounds"]
            out.append("  Joint with the file's other machines (one accelerometer chain): the "
                       f"gain {jt['fitted_gain']:.3g} the machines want together is ruled out "
                       "by the readings of "
                       + ", ".join(f"the {m} machine (at most {bounds[m]:.2f})"
                                   for m in jt["contradicted_by"])
                       + ": the shared-gain hypothesis fails, and this machine is diagnosed "
                       "alone" + ("" if jt["decision_robust"] else " (undecided: a bound lies "
                                  "within the gain search's precision)"))
        elif jt["kept"]:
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
    for fit in md.checks.get("shared", []):
        own = "; ".join(f"{m}: " + ", ".join(f"{k} = {v:.4g}" for k, v in vals.items())
                        for m, vals in fit["separate_params"].items())
        if fit["hypothesis"] == "kept":
            vals = ", ".join(f"{k} = {v:.4g}" + (f" +/- {fit['stderr'][k]:.2g}"
                                                 if fit["stderr"][k] is not None else "")
                             for k, v in fit["params"].items())
            out.append(f"  Shared hardware ({fit['role']}, with "
                       f"{', '.join(m for m in fit['machines'] if m != md.machine)}): "
                       f"{fit['effect']} fitted to one value, {vals} (alone: {own})")
        else:
            out.append(f"  Shared hardware ({fit['role']}): one {fit['effect']} for "
                       f"{', '.join(fit['machines'])} is rejected by the data (score "
                       f"{fit['joint_score']:.1f} against {fit['separate_score']:.1f} each "
                       f"alone): the shared hypothesis fails, each keeps its own ({own})")
    ch = md.chosen
    if ch.widened:
        out.append(f"  Fitted again over wider ranges ({', '.join(ch.widened)}), at most to "
                   "each parameter's physical limit (its effect module's bounds).")
    note = bound_note(ch.estimates) if ch.effect == md.best_effect else None
    if note is not None:
        out.append("  " + note)
    return out


def render(diag: Diagnosis) -> str:
    """The readable account of a diagnosis: per machine the baseline's errors, the ranked
    candidates, the chosen model's fit report, the verdict and the checks."""
    head = [f"shakerctl diagnose: {diag.data_path} (scenario {diag.scenario_path})",
            "Residuals are weighed against the reading resolution: strokes 1/32 in, "
            "accelerations 0.25 g; cv = leave-one-frequency-out cross-validation.", ""]
    return "\n".join(head) + "\n\n".join(render_machine(m) for m in diag.machines.values())
