"""Benchmark: fast steady state vs the straightforward python-control integration.

Run: ``python -m pytest tests/benchmarks/test_bench_steady.py -s``.

For one point per effect, the brute force (``simulate_bruteforce``: ``input_output_response``
of ``nlsys`` from the linear steady state until the slowest mode has decayed, LSODA, rtol
1e-6) is timed against the fast solver on the same point -- alone and
per point of a batched call on the machine's whole thesis grid (36 constant-machine points,
80 variable-machine points; the way a fit calls it) -- and the readings are compared
(must agree to 0.5 %).  The 100x requirement is asserted on the batched per-point cost and on
the lone point.  Then the batched throughput on each machine's grid.
"""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from shakerctl.effects import (
    Clearance,
    CoulombFriction,
    FluidCompliance,
    OrificeQuadratic,
    RodKinematics,
)
from shakerctl.model.scenario import load_scenario
from shakerctl.model.valve import damping_lb_s_in
from shakerctl.solvers.steady import (
    simulate_bruteforce,
    steady_state,
    steady_states,
)

SC = load_scenario()
MEAS = SC.measurement
CON = SC.constant.with_beam_damping_ratio(0.03)
VAR = SC.variable.with_beam_damping_ratio(0.03)

def _grid(machine):
    """The thesis's test grid of a machine: plants, frequencies, damping per point."""
    if machine == "constant":
        g = SC.constant_grid
        pts = list(itertools.product(g.spring_lb_in, g.added_weight_lb, g.freq_cpm))
        return [CON.plant(k, w) for k, w, _ in pts], np.array([f for *_, f in pts]), None
    g = SC.variable_grid
    pts = list(itertools.product(g.added_weight_lb, g.freq_cpm, g.valve_deg))
    plants = [VAR.plant(68.0, w) for w, _, _ in pts]
    c = damping_lb_s_in([a for *_, a in pts], VAR.valve)
    return plants, np.array([f for _, f, _ in pts]), c


POINTS = [
    ("clearance/constant", CON.plant(52.0, 0.0), 457.0, None, Clearance(0.03, 3e4)),
    ("clearance/variable", VAR.plant(68.0, 0.0), 408.0, 3.0, Clearance(0.05, 3e4)),
    ("coulomb_friction", VAR.plant(68.0, 35.0), 457.0, 4.0, CoulombFriction(70.0)),
    ("orifice_quadratic", VAR.plant(68.0, 0.0), 408.0, 0.08, OrificeQuadratic()),
    ("rod_kinematics", VAR.plant(68.0, 0.0), 498.0, 3.0, RodKinematics(6.0)),
    ("fluid_compliance", VAR.plant(68.0, 35.0), 325.0, 6.0, FluidCompliance(1500.0)),
]


def _best_of(fn, n=3):
    best = np.inf
    out = None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _grid_damping(machine, eff):
    plants, freq, c = _grid(machine)
    if isinstance(eff, OrificeQuadratic):
        lin = steady_states(plants, freq, c, None, MEAS)
        c = OrificeQuadratic.c2_for(c, lin.v_rel_amp_in_s)
    return plants, freq, c


@pytest.mark.parametrize("case", POINTS, ids=[p[0] for p in POINTS])
def test_fast_vs_bruteforce(case):
    """Per point: brute force vs fast (alone, cold) and fast inside a batched grid call."""
    name, plant, freq, damping, eff = case
    t0 = time.perf_counter()
    brute = simulate_bruteforce(plant, freq, damping, eff, MEAS)
    t_brute = time.perf_counter() - t0
    t_fast, fast = _best_of(lambda: steady_state(plant, freq, damping, eff, MEAS))
    plants, gfreq, gc = _grid_damping(plant.machine, eff)
    t_grid, _ = _best_of(lambda: steady_states(plants, gfreq, gc, eff, MEAS), n=2)
    per_point = t_grid / len(gfreq)
    e_s = fast.stroke_pp_in / brute.stroke_pp_in - 1.0
    e_a = fast.accel_0p_in_s2 / brute.accel_0p_in_s2 - 1.0
    print(f"\n[{name}] brute force (python-control input_output_response, "
          f"{brute.extra['seconds']:.1f} s simulated) {t_brute:.2f} s/point | fast alone "
          f"({fast.method}) {1e3 * t_fast:.1f} ms -> {t_brute / t_fast:.0f}x | fast in a "
          f"{len(gfreq)}-point grid call {1e3 * per_point:.2f} ms/point -> "
          f"{t_brute / per_point:.0f}x | stroke err {e_s:+.1e}, accel err {e_a:+.1e}")
    assert abs(e_s) < 5e-3 and abs(e_a) < 5e-3
    assert t_brute / per_point >= 100.0
    assert t_brute / t_fast >= 100.0


GRID_CASES = [
    ("constant", Clearance(0.03, 3e4)),
    ("constant", RodKinematics(6.0)),
    ("variable", Clearance(0.03, 3e4)),
    ("variable", CoulombFriction(70.0)),
    ("variable", OrificeQuadratic()),
    ("variable", FluidCompliance(1500.0)),
    ("variable", None),
]


@pytest.mark.parametrize("case", GRID_CASES, ids=[f"{m}-{e.name if e else 'baseline'}"
                                                  for m, e in GRID_CASES])
def test_batched_grid_throughput(case):
    machine, eff = case
    plants, freq, c = _grid_damping(machine, eff)
    t0 = time.perf_counter()
    r = steady_states(plants, freq, c, eff, MEAS)
    t_all = time.perf_counter() - t0
    n = len(freq)
    nonper = sum(m == "cycles-median" for m in r.method)
    print(f"\n[{machine} grid, {eff.name if eff else 'baseline'}] {n} points: "
          f"{t_all:.2f} s ({1e3 * t_all / n:.1f} ms/point); {nonper} non-periodic "
          f"(median over cycles)")
    assert np.all(np.isfinite(r.stroke_pp_in)) and np.all(np.isfinite(r.accel_0p_in_s2))


@pytest.mark.parametrize("machine", ["constant", "variable"])
def test_compiled_march_vs_numpy(machine):
    """The fallback march of chaotic contact points: the compiled kernel (``march_jit``)
    against the vectorised numpy integration it replaces (``shooting.integrate``, the same
    steps), on a batch of impacting points for ``FALLBACK_CYCLES`` cycles."""
    from shakerctl.solvers import march_jit, shooting
    from tests.impacting import impacting_batch

    _, _, model, omega, x0 = impacting_batch(CON if machine == "constant" else VAR, MEAS, 20)
    b = omega.size
    n, cyc = 256, shooting.FALLBACK_CYCLES
    march_jit.integrate(model.take(np.arange(1)), omega[:1], x0[:, :1], n, 1)  # compile/load
    t0 = time.perf_counter()
    ref = shooting.integrate(model, omega, x0, n, cycles=cyc, record=b, compiled=False)
    t_np = time.perf_counter() - t0
    t0 = time.perf_counter()
    got = march_jit.integrate(model, omega, x0, n, cyc, record=b)
    t_jit = time.perf_counter() - t0
    # chaotic: rounding differences grow, so compare the first cycle only
    first = np.max(np.abs(got[1][:, :n] - ref[1][:, :n])) / np.max(np.abs(ref[1][:, :n]))
    print(f"\n[{machine} march] {b} impacting points x {cyc} cycles x {n} steps: numpy "
          f"{t_np:.2f} s, compiled {t_jit:.3f} s, ratio {t_np / t_jit:.0f}x; first-cycle "
          f"beam displacement agrees to {first:.1e}")
    assert first < 1e-9
    assert t_np / t_jit > 10.0
