"""The diagnosis of a measured file: every machine on its own, then jointly where the machines
share hardware (:mod:`.joint`: one accelerometer chain)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from shakerctl.analyses.diagnose import checks, joint, surrogate
from shakerctl.analyses.diagnose import fit as fit_tables
from shakerctl.analyses.diagnose.candidates import SENSOR, SENSOR_PRIOR_PENALTY
from shakerctl.analyses.diagnose.context import Context
from shakerctl.analyses.diagnose.core import (
    DEFAULT_BEAM_DAMPING_RATIO,
    MARGIN,
    _chi2,
    _diagnose_machine,
    _Fitted,
    score,
)
from shakerctl.analyses.diagnose.fit import (
    Problem,
    Table,
    fit_candidate,
    make_problem,
    surrogate_predict,
)
from shakerctl.analyses.diagnose.result import (
    CandidateResult,
    Decision,
    Diagnosis,
    MachineDiagnosis,
    groups,
)
from shakerctl.analyses.diagnose.shared import MachinePass, share_hardware
from shakerctl.analyses.measured import MeasuredData, load_measured, machine_valves
from shakerctl.errors import InputError
from shakerctl.model.scenario import Scenario, load_scenario
from shakerctl.solvers.executor import Executor, LocalProcesses, current, with_executor


@with_executor
def diagnose(data: MeasuredData | str | Path, scenario: Scenario | str | Path | None = None,
             *, beam_damping_ratio: float | None = None, effects: Sequence[str] | None = None,
             cv: bool = True, executor: Executor | None = None) -> Diagnosis:
    """Find what the baseline model gets wrong in measured data and name the cause.

    Parameters
    ----------
    data
        measured readings (:func:`shakerctl.analyses.measured.load_measured` or a path).
    scenario
        the machines and the measurement model (default: the embedded Kramer (1967) one).
    beam_damping_ratio
        structural damping of the beam in every model; default the scenario's, or
        :data:`DEFAULT_BEAM_DAMPING_RATIO` where the scenario has 0 (a few percent).
    effects
        restrict the candidates (default: every effect that applies to the machine).
    cv
        run leave-one-frequency-out cross-validation (otherwise ``cv_*`` are in-sample).
    executor
        where the nonlinear tables run (:mod:`.executor`; None: local processes); same result.

    Returns
    -------
    Diagnosis
        per machine: the candidates' fits and scores, the named cause, its fitted model and
        the checks (``summary()``, ``plot()``, ``machines[name].chosen``).

    Examples
    --------
    The worked example of a constant-stroke trunk shaker whose crank is worn to 94 % of its
    throw (paths from the repository's root):

    >>> import shakerctl as sk
    >>> from shakerctl.analyses.diagnose.estimates import rounded
    >>> d = sk.diagnose("scenarios/examples/trunk_measured.csv",
    ...                 "scenarios/examples/trunk_shaker.toml")
    >>> md = d.machines["trunk"]
    >>> md.best_effect, md.checks["verdict"]["verdict"]
    ('crank_throw', 'explained')
    >>> e = md.chosen.estimates[0]
    >>> f"{e.name} = {rounded(e.value, e.stderr)}"
    'throw_scale = 0.9401 +/- 0.0014'

    References
    ----------
    Kramer (1967), Test Apparatus and Results (the measured file's readings); Schwarz, G.
    (1978), Estimating the dimension of a model, *Ann. Statist.* 6, 461-464 (the score's
    penalty).
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    md = (data if isinstance(data, MeasuredData)
          else load_measured(data, machines=machine_valves(sc)))
    out: dict[str, MachineDiagnosis] = {}
    passes: dict[str, MachinePass] = {}
    jobs = []
    for name, mdata in md.machines.items():
        prob = make_problem(mdata, sc.measurement)
        if prob.n == 0 or not (prob.has_s.any() or prob.has_a.any()):
            raise InputError(f"no readings for the {name} machine", path=md.path)
        zeta = beam_damping_ratio
        if zeta is None:
            zeta = sc.machine(name).beam_damping_ratio or DEFAULT_BEAM_DAMPING_RATIO
        jobs.append((prob, sc, zeta, effects, cv, None, False))
    for (prob, _, zeta, *_), (name, (d, fitted)) in zip(
            jobs, zip(md.machines, _machine_passes(jobs), strict=True), strict=True):
        out[name] = d
        passes[name] = MachinePass(prob, zeta, fitted)
    # one accelerometer chain records every machine of a file (Kramer (1967), Test Apparatus):
    # a gain error is at most the smallest of the machines' bounds
    bounds = [d.checks["model_free"]["accel_ratio"]["gain_upper_bound"] for d in out.values()]
    shared = min((b for b in bounds if b is not None), default=None)
    if len(out) > 1 and shared is not None:
        for name, d in out.items():
            mf = {**d.checks["model_free"], "shared_gain_upper_bound": shared}
            out[name] = dataclasses.replace(d, checks={**d.checks, "model_free": mf})
    if len(out) > 1 and effects is None and "measurement" in sc.shared:
        out, passes = _joint_gain(out, passes, sc, cv)
    if len(out) > 1 and effects is None:
        contexts = {m: Context(sc.machine(m).with_beam_damping_ratio(p.beam_damping_ratio),
                               p.beam_damping_ratio, sc.measurement)
                    for m, p in passes.items()}
        out = share_hardware(out, passes, contexts, sc.shared, MARGIN)
    return Diagnosis(md.path, str(sc.source), out)


PassJob = tuple[Problem, Scenario, float, "Sequence[str] | None", bool,
                "Mapping[str, Table] | None", bool]


def _machine_pass(job: PassJob) -> tuple[MachineDiagnosis, dict[str, _Fitted],
                                         dict[tuple[object, ...], Table]]:
    """One machine's diagnosis (:func:`.core._diagnose_machine`) and the tables it built."""
    prob, sc, zeta, effects, cv, tables, physical_only = job
    known = fit_tables.cached_keys()
    d, fitted = _diagnose_machine(prob, sc, zeta, effects, cv, tables,
                                  physical_only=physical_only)
    return d, fitted, fit_tables.cached_since(known)


def _machine_passes(jobs: Sequence[PassJob]
                    ) -> list[tuple[MachineDiagnosis, dict[str, _Fitted]]]:
    """:func:`_machine_pass` of every machine: each in a worker process of its own where the
    executor is local processes (the machines' diagnoses are independent; each one's tables
    are kept here for the joint pass), else one after the other."""
    if _local_workers(len(jobs)) < 2:
        return [_diagnose_machine(p, sc, z, e, c, t, physical_only=po)
                for p, sc, z, e, c, t, po in jobs]
    surrogate.warm()  # compiled before forking: the workers inherit it
    outs = LocalProcesses(_local_workers(len(jobs))).map(_machine_pass, jobs)
    for _, _, built in outs:
        fit_tables.keep(built)
    return [(d, fitted) for d, fitted, _ in outs]


def _local_workers(n_jobs: int) -> int:
    """How many local worker processes run ``n_jobs`` whole-machine jobs: the local executor's
    workers, at most one a job (1: run them here, as with a cluster, whose workers take only
    the tables)."""
    ex = current()
    if not isinstance(ex, LocalProcesses):
        return 1
    return max(1, min(ex.workers, n_jobs))


def _surrogate_score(tab: Table, prob: Problem) -> float:
    """The candidate's score when fitted to ``prob`` on its whole-range table ``tab``."""
    fit = fit_candidate(tab, prob)
    s, lna = surrogate_predict(tab, prob, np.arange(prob.n), fit.phi, fit.lnlocal)
    x_s, x_a, n_s, n_a = _chi2(prob, s, np.exp(lna))
    cand = tab.cand
    k = cand.n_global + (int(np.isfinite(fit.lnlocal).sum()) if cand.local is not None else 0)
    return score(x_s, x_a, n_s, n_a, k) + cand.prior_penalty


def _best_scores(job: tuple[Sequence[Table], Problem, Sequence[float]]) -> list[float]:
    """The best score of the tables' candidates on ``prob`` at each gain."""
    tabs, prob, gains = job
    return [min(_surrogate_score(t, _scaled(prob, g)) for t in tabs) for g in gains]


def _scaled(prob: Problem, gain: float) -> Problem:
    """The readings with every acceleration divided by ``gain`` (their standard deviations
    unchanged: a model's accelerations times the gain are scored exactly so)."""
    return dataclasses.replace(prob, accel=prob.accel / gain)


def _joint_gain(out: dict[str, MachineDiagnosis],
                passes: Mapping[str, MachinePass], sc: Scenario, cv: bool
                ) -> tuple[dict[str, MachineDiagnosis], dict[str, MachinePass]]:
    """Every machine diagnosed again with the one gain of the shared accelerometer chain
    (:mod:`.joint`): the physical candidates at the joint gain, or at 1 where the gain does not
    earn its place."""
    phys = {m: [fd.coarse for fd in ps.fitted.values() if fd.cand.base is None
                and fd.cand.name != "sensor_gain"] for m, ps in passes.items()}

    def objective_at(gains: Sequence[float]) -> list[float]:
        jobs = [(phys[m], passes[m].prob, list(gains)) for m in passes]
        workers = _local_workers(len(jobs)) if len(gains) > 1 else 1
        per = (LocalProcesses(workers).map(_best_scores, jobs) if workers > 1
               else [_best_scores(j) for j in jobs])
        return [sum(v[i] for v in per) for i in range(len(gains))]

    g_best, j_best, grid, j_one = joint.minimise_log(
        lambda g: objective_at([g])[0], SENSOR.min, SENSOR.max, also=1.0, f_many=objective_at)
    assert j_one is not None
    n_all = sum(int(p.prob.has_s.sum() + p.prob.has_a.sum()) for p in passes.values())
    penalty = float(np.log(n_all)) + SENSOR_PRIOR_PENALTY
    earned = j_best + penalty < j_one - MARGIN
    bounds = tuple(out[m].checks["model_free"]["accel_ratio"]["gain_upper_bound"]
                   for m in passes)
    shared = joint.SharedGain(g_best, j_best, j_one, penalty, earned, tuple(passes),
                              tuple(grid), bounds)
    if shared.contradicted_by:
        # the shared gain fails for a machine: each machine as it is alone
        return {m: _alone(d, shared) for m, d in out.items()}, dict(passes)
    kept = shared.kept
    gain = g_best if kept else 1.0
    new: dict[str, MachineDiagnosis] = {}
    new_passes: dict[str, MachinePass] = {}
    jobs = [(_scaled(ps.prob, gain), sc, ps.beam_damping_ratio, None, cv,
             {n: fd.coarse for n, fd in ps.fitted.items()}, True)
            for ps in passes.values()]
    for (m, ps), job, (md2, fitted2) in zip(passes.items(), jobs, _machine_passes(jobs),
                                            strict=True):
        new[m] = _with_gain(md2, out[m], ps.prob, gain, kept, shared)
        new_passes[m] = MachinePass(job[0], ps.beam_damping_ratio, fitted2,
                                    gain if kept else None)
    return new, new_passes


def _alone(md: MachineDiagnosis, shared: joint.SharedGain) -> MachineDiagnosis:
    """A machine's own diagnosis, with the joint fit that the machines' readings contradict
    recorded beside it."""
    info = _joint_info(shared, md, md.problem, shared.value)
    return dataclasses.replace(md, checks={**md.checks, "joint": info})


def _joint_info(shared: joint.SharedGain, separate: MachineDiagnosis, prob: Problem,
                gain: float) -> dict[str, object]:
    """The joint gain's summary beside what the machine names alone, with its readings no
    periodic motion can give at ``gain`` (the model-free bound, :func:`.checks.gain_bounds`)."""
    _, _, bounds = checks.gain_bounds(prob)
    return {**shared.summary(), "separate_best_effect": separate.best_effect,
            "separate_params": dict(separate.chosen.params),
            "points_above_bound": int(np.sum(bounds < gain))}


def _with_gain(md: MachineDiagnosis, separate: MachineDiagnosis, prob: Problem, gain: float,
               kept: bool, shared: joint.SharedGain) -> MachineDiagnosis:
    """The second pass's diagnosis named as the joint model: with a kept gain every candidate
    is ``<effect>+sensor_gain`` (the baseline at the gain ``sensor_gain``) with the shared
    ``accel_gain`` in its parameters and its accelerations; the plain baseline stays the
    reference of the gains."""
    def named(r: CandidateResult) -> CandidateResult:
        return r.with_gain(gain, SENSOR_PRIOR_PENALTY) if kept else r

    def name_of(e: str) -> str:
        if not kept:
            return e
        return "sensor_gain" if e in ("none", "baseline") else f"{e}+sensor_gain"

    cands = [named(r) for r in md.candidates]
    if kept:
        cands.append(named(md.baseline))
        cands.sort(key=lambda r: r.score)
    dec = Decision(name_of(md.decision.best_effect),
                   tuple(name_of(e) for e in md.decision.tied), md.decision.robust)
    chosen = next((c for c in cands if c.effect == dec.best_effect), separate.baseline)
    verdict = checks.verdict(prob, chosen.stroke_model, chosen.accel_model, groups(prob))
    joint_info = _joint_info(shared, separate, prob, gain)
    return dataclasses.replace(
        md, problem=prob, baseline=separate.baseline, candidates=tuple(cands),
        best_effect=dec.best_effect, decision=dec,
        checks={**separate.checks, "verdict": verdict, "joint": joint_info})
