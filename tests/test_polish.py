"""The exact polish of a zoomed fit (:mod:`shakerctl.analyses.diagnose.polish`)."""

from __future__ import annotations

import numpy as np
import pytest

from shakerctl.analyses.diagnose.candidates import (
    Candidate,
    Context,
    with_gain,
)
from shakerctl.analyses.diagnose.fit import Fit, Table, make_problem
from shakerctl.analyses.diagnose.polish import MIN_STEP, best_gain, polish
from shakerctl.analyses.measured import parse_measured
from shakerctl.model.parameter import Parameter
from shakerctl.model.scenario import load_scenario

CSV = ("machine,freq_cpm,spring_lb_in,added_weight_lb,valve_deg,stroke_pp_in,accel_0p_in_s2\n"
       "constant,325,38,0,,1.50,900\n"
       "constant,408,38,0,,1.55,1500\n"
       "constant,535,68,35,,1.60,2600\n")
SC = load_scenario()
PROB = make_problem(parse_measured(CSV).machines["constant"], SC.measurement)
CTX = Context(SC.constant, 0.02, SC.measurement)
A_SPEC = Parameter("a", 0.5, 0.0, 1.0, (0.0, 1.0), log=False)
B_SPEC = Parameter("b", 0.5, 0.0, 1.0, (0.0, 1.0), log=False)
TRUE_A, TRUE_B = 0.62, 0.37


def _valley(ctx, f, k, w, local, th):  # noqa: ANN001, ANN202 - an Evaluator
    """Strokes exact at (TRUE_A, TRUE_B); accelerations off by a narrow valley in ``b``
    (1 % wide, as the impact readings in contact stiffness) that depends on ``a``."""
    a, b = th[:, 0], th[:, 1]
    floor = TRUE_B + 0.3 * (a - TRUE_A)
    s = PROB.stroke + 0.02 * (a - TRUE_A)
    acc = PROB.accel * np.exp(0.5 * np.tanh(((b - floor) / 0.01) ** 2) * np.sign(b - floor)
                              + 0.01 * (a - TRUE_A))
    return s, acc


CAND = Candidate("valley", "constant", (A_SPEC, B_SPEC), None, _valley, "test", "test",
                 nonlinear=True)


def _objective(s: np.ndarray, a: np.ndarray) -> float:
    rs = (PROB.stroke - s) / PROB.sig_s
    ra = (np.log(PROB.accel) - np.log(a)) / PROB.sig_a
    return float(rs @ rs + ra @ ra)


def _table(cand: Candidate) -> Table:
    axes = tuple(np.linspace(0.0, 1.0, 4) for _ in cand.params)
    return Table(cand, axes, np.zeros(0), np.zeros(0), None)


def test_best_gain_is_the_least_squares_gain() -> None:
    a = PROB.accel / 1.07
    assert best_gain(PROB, a, 0.5, 5.0) == pytest.approx(1.07, rel=1e-12)
    assert best_gain(PROB, a, 0.5, 1.05) == 1.05  # bounded


def test_polish_finds_the_valley_floor_and_never_worsens() -> None:
    start = np.array([0.55, 0.45])  # off the floor (b_floor = 0.349 at a = 0.55)
    th = np.tile(start, (PROB.n, 1))
    pred = _valley(CTX, PROB.freq, PROB.spring, PROB.weight, None, th)
    fit = Fit(start, np.zeros(0), _objective(*pred), None, 6)
    new, (s, a) = polish(CAND, _table(CAND), PROB, CTX, fit, pred, _objective)
    assert new.cost <= fit.cost
    assert new.cost == pytest.approx(_objective(s, a))
    floor = TRUE_B + 0.3 * (new.phi[0] - TRUE_A)
    assert abs(new.phi[1] - floor) < 2 * MIN_STEP  # on the floor, to the smallest step
    assert new.cost < 0.05 * fit.cost


def test_polish_solves_the_gain_of_a_combination() -> None:
    combo = with_gain(CAND)
    start = np.array([0.55, 0.45, float(combo.params[-1].to_phi(1.0))])

    def biased(ctx, f, k, w, local, th):  # noqa: ANN001, ANN202
        s, acc = _valley(ctx, f, k, w, local, th)
        return s, acc / 1.2

    base = Candidate("valley", "constant", (A_SPEC, B_SPEC), None, biased, "t", "t",
                     nonlinear=True)
    combo = with_gain(base)
    th = np.tile(start[:2], (PROB.n, 1))
    s0, a0 = biased(CTX, PROB.freq, PROB.spring, PROB.weight, None, th)
    fit = Fit(start, np.zeros(0), _objective(s0, a0), None, 6)
    new, (s, a) = polish(combo, _table(combo), PROB, CTX, fit, (s0, a0), _objective)
    gain = float(combo.params[-1].to_phys(new.phi[-1]))
    assert gain == pytest.approx(best_gain(PROB, a / gain, 0.5, 5.0), rel=1e-9)
    assert new.cost < fit.cost
