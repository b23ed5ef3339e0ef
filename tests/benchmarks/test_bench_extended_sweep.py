"""Benchmark: the extended sweep of a clearance model against python-control brute force.

Run: ``python -m pytest tests/benchmarks/test_bench_extended_sweep.py -s``

Grid: 8 valve angles (0-90 deg) x 701 frequencies (100-800 cpm) = 5,608 points of the
variable machine (K = 68 lb/in, no added weight, beam damping ratio 0.05) with a clearance of
0.03 in and a contact stiffness of 3e4 lb/in in the crank link, solved by
:func:`shakerctl.analyses.extended_sweep.run_extended_sweep` (the batched ``steady_states``
in interleaved chunks over the local worker processes, ``SHAKERCTL_WORKERS``).  The
straightforward alternative integrates each point with
``simulate_bruteforce`` (python-control ``input_output_response`` until the transient has
died); it is timed on 3 points of the grid and its per-point time compared with the batch's,
in the same run, and the readings are checked against it.  Target: >= 5,000 steady states per
second (printed; see the module docstring of :mod:`shakerctl.solvers.steady` for the solver).
"""

from __future__ import annotations

import time

import numpy as np

from shakerctl.analyses.extended_sweep import run_extended_sweep
from shakerctl.effects import Clearance
from shakerctl.model.fitted_toml import FittedModel, FittedSource
from shakerctl.model.scenario import load_scenario
from shakerctl.solvers.steady import simulate_bruteforce

ANGLES = np.array([0.0, 20.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0])
FREQ = np.linspace(100.0, 800.0, 701)
ZETA = 0.05
TARGET_PER_S = 5000.0


def test_bench_extended_sweep() -> None:
    sc = load_scenario()
    eff = Clearance(0.03, 3.0e4)
    fm = FittedModel("variable", "clearance", (eff,),
                     {"clearance": eff.estimated()}, ZETA,
                     FittedSource("bench", "0" * 64))
    run_extended_sweep(sc.variable, fm, sc.measurement, FREQ[:8], [68.0], [0.0],
                       valve_deg=ANGLES[:2])  # warm-up (compiled kernels)
    t0 = time.perf_counter()
    res = run_extended_sweep(sc.variable, fm, sc.measurement, FREQ, [68.0], [0.0],
                             valve_deg=ANGLES)
    t_all = time.perf_counter() - t0
    n = res.size
    assert n == len(ANGLES) * len(FREQ)
    rate = n / res.solve_s
    plant = sc.variable.with_beam_damping_ratio(ZETA).plant(68.0, 0.0)
    sample = [(1, 300), (4, 408), (7, 600)]  # (angle index, frequency index)
    t_bf = []
    worst = 0.0
    for m, i in sample:
        c = float(res.linear.damping_lb_s_in[m])  # type: ignore[index]
        chaotic = res.method[0, 0, m, i] == "cycles-median"
        t1 = time.perf_counter()
        bf = simulate_bruteforce(plant, float(FREQ[i]), c, eff, sc.measurement,
                                 cycles=24 if chaotic else 4)
        t_bf.append(time.perf_counter() - t1)
        err = abs(res.stroke_pp_in[0, 0, m, i] / bf.stroke_pp_in - 1)
        worst = max(worst, err)
        assert err < (1.5e-2 if chaotic else 5e-3), (m, i, err)
    per_bf = float(np.mean(t_bf))
    ratio = per_bf / (res.solve_s / n)
    c = res.counts()
    print(f"\nextended sweep benchmark: {n:,} points ({len(ANGLES)} angles x {len(FREQ)} freq), "
          f"clearance 0.03 in, 3e4 lb/in, variable machine")
    print(f"  batched steady_states : {res.solve_s:7.2f} s  {rate:9.0f} steady states/s "
          f"(whole extended sweep with the linear one: {t_all:.2f} s)")
    print(f"  periodic {c['periodic']}, stable {c['stable']}, unstable {c['unstable']}, "
          f"not converged {c['not_computed']}, jumps {c['jumps']}")
    print(f"  brute force           : {per_bf:7.2f} s per point (mean of {len(sample)}); "
          f"stroke agreement {worst:.2e} (worst)")
    print(f"  ratio                 : {ratio:9.0f} x per point   (target: >= "
          f"{TARGET_PER_S:,.0f} steady states/s: {'met' if rate >= TARGET_PER_S else 'NOT met'})")
    assert ratio > 10
