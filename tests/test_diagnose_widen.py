"""A best model fitted at an end of its parameter's range of interest is fitted again over a
wider range, at most to the effect module's declared (physical) bounds."""

from __future__ import annotations

import numpy as np
import pytest

from shakerctl.analyses.diagnose import diagnose
from shakerctl.analyses.diagnose.candidates import catalogue
from shakerctl.analyses.diagnose.core import widened
from shakerctl.analyses.measured import parse_measured
from shakerctl.effects import EFFECTS, SupportStiffness
from shakerctl.solvers.steady import steady_states
from tests import diagnose_generator as gen


def _cand(name: str, machine: str = "variable"):  # noqa: ANN202
    return next(c for c in catalogue(machine, machine == "variable") if c.name == name)


def test_widened_moves_the_end_out_by_half_the_span_keeping_the_node_density() -> None:
    cand = _cand("fluid_compliance+sensor_gain")
    (p, g) = cand.params
    w = widened(cand, {p.name: "min"})
    wp, wg = w.params
    # log scale: [800, 4000] -> [800 / sqrt(5), 4000]; 1.5x the log span, 1.5x the nodes
    assert wp.min == pytest.approx(p.min / np.sqrt(p.max / p.min)) and wp.max == p.max
    assert wp.interest == (wp.min, wp.max) and wp.nodes == int(np.ceil(1.5 * p.nodes))
    assert wg == g  # not named: unchanged
    assert w.base is not None and w.base.params[0] == wp  # the reused table's candidate too
    # repeated: at most the declared bound (100 lb/in)
    for _ in range(6):
        w = widened(w, {p.name: "min"})
    declared = EFFECTS["fluid_compliance"].parameter(p.name)
    assert w.params[0].min == declared.min
    # a linear-scale parameter, upper end
    t = _cand("crank_throw", "constant").params[0]
    wt = widened(_cand("crank_throw", "constant"), {t.name: "max"}).params[0]
    assert wt.max == pytest.approx(t.max + 0.5 * (t.max - t.min)) and wt.min == t.min


def test_a_stiffness_beyond_the_range_of_interest_is_found() -> None:
    """Support stiffness 100 lb/in (range of interest 1-40, declared 0.1-200) hidden in the
    constant machine's test grid (exact linear steady state, the generator's reading noise):
    the first fit ends at 40 lb/in; widened, it recovers the hidden value."""
    sc = gen.test_scenario()
    pts = gen.grid_points("constant")
    plants = [sc.machine("constant").plant(k, w) for (_, k, w, _) in pts]
    truth = 100.0
    r = steady_states(plants, np.array([p[0] for p in pts]), None, SupportStiffness(truth),
                      sc.measurement)
    rng = np.random.default_rng(11)
    s, a = gen.measure(np.asarray(r.stroke_pp_in), np.asarray(r.accel_0p_in_s2), sc, rng)
    diag = diagnose(parse_measured(gen.to_csv("constant", pts, s, a), "gen"), sc)
    md = diag["constant"]
    assert md.best_effect.split("+")[0] == "support_stiffness", md.best_effect
    ch = md.chosen
    assert ch.widened == ("support_stiffness_lb_in",)
    assert ch.params["support_stiffness_lb_in"] == pytest.approx(truth, rel=0.2)
    assert "support_stiffness_lb_in" not in ch.at_bound
