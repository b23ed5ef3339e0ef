"""The diagnosis result objects: JSON summary (one object per machine) and before/after plots."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analysis.diagnose.fit import ParamEstimate, Problem

if TYPE_CHECKING:
    from matplotlib.figure import Figure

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
    estimates: tuple[ParamEstimate, ...]  # global and per-angle, with stderr and bounds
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

    def metrics(self) -> dict[str, Any]:
        return {"stroke_rms_in": self.stroke_rms_in, "accel_log_rms": self.accel_log_rms,
                "cv_stroke_rms_in": self.cv_stroke_rms_in}

    def summary(self) -> dict[str, Any]:
        return {"effect": self.effect, "params": dict(self.params), **self.metrics(),
                "score": self.score, "score_tolerance": self.score_tol}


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

    def summary(self) -> dict[str, Any]:
        return {"best_effect": self.best_effect,
                "not_separable": [e for e in self.decision.tied if e != self.best_effect],
                "decision_robust": self.decision.robust,
                "baseline": self.baseline.metrics(),
                "candidates": [c.summary() for c in self.candidates], "gain": self.gain}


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
        from shakerctl.analysis.diagnose.report import render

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
