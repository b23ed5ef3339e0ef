"""Benchmark: ``diagnose`` on the thesis's measured file (target: < 30 s on 2 cores).

Cold start: the diagnosis's table cache is cleared first, so every steady state is computed.
The straightforward alternative -- bounded least squares on every candidate with the
steady-state solver inside the residual (finite-difference Jacobian over all parameters,
per-angle damping included), refitted for every leave-one-frequency-out fold -- is far too
slow to run here; its cost is *estimated* in the same run from the measured time of one model
evaluation at all points of each candidate, times ``(n_params + 1)`` evaluations per
iteration, 15 iterations, ``1 + n_frequencies`` fits.
Times are wall clock and CPU summed over the main and worker processes (the cores are shared:
the CPU total is what one free core would take, an upper bound for 2 free cores).  Run:
``python -m pytest tests/benchmarks/test_bench_diagnose.py -s``.
"""

from __future__ import annotations

import resource
import time

import numpy as np

from shakerctl.analyses.diagnose import diagnose
from shakerctl.analyses.diagnose.candidates import catalogue
from shakerctl.analyses.diagnose.context import Context
from shakerctl.analyses.diagnose.fit import clear_table_cache, make_problem
from shakerctl.analyses.measured import load_measured
from shakerctl.model.scenario import default_scenario_path, load_scenario

MEASURED = default_scenario_path().parent / "data" / "kramer1967_measured.csv"
TARGET_S = 30.0
ITERATIONS = 15


def _straightforward_estimate() -> float:
    sc = load_scenario()
    data = load_measured(MEASURED)
    total = 0.0
    for name, md in data.machines.items():
        prob = make_problem(md, sc.measurement)
        ctx = Context(sc.machine(name).with_beam_damping_ratio(0.02), 0.02,
                      sc.measurement)
        n_freq = len(np.unique(prob.freq))
        for cand in catalogue(name, name == "variable"):
            theta = np.tile([p.to_phys(0.5) for p in cand.params], (prob.n, 1)).reshape(
                prob.n, cand.n_global)
            local = None if cand.local is None else np.full(prob.n, float(
                np.sqrt(cand.local.interest[0] * cand.local.interest[1])))
            t0 = time.perf_counter()
            cand.evaluate(ctx, prob.freq, prob.spring, prob.weight, local, theta)
            one = time.perf_counter() - t0
            k = cand.n_global + (prob.n_groups if cand.local is not None else 0)
            total += one * (k + 1) * ITERATIONS * (1 + n_freq)
    return total


def _reference_loop_s() -> float:
    """Seconds for 10^7 additions in a Python loop: how fast this machine runs Python today
    (shared cloud cores vary by 1.5x or more between hours), printed beside the timing."""
    t0 = time.perf_counter()
    s = 0
    for i in range(10_000_000):
        s += i
    return time.perf_counter() - t0


def test_bench_diagnose_measured_file() -> None:
    ref = _reference_loop_s()
    clear_table_cache()
    t0, c0 = time.perf_counter(), time.process_time()
    k0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    diag = diagnose(MEASURED)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    k1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_all = cpu + (k1.ru_utime - k0.ru_utime) + (k1.ru_stime - k0.ru_stime)
    est = _straightforward_estimate()
    print(f"\ndiagnose {MEASURED.name}: {wall:.1f} s wall, {cpu_all:.1f} s CPU in all processes "
          f"({cpu:.1f} s in the main one; tables are built by 2 workers); target {TARGET_S:g} s "
          f"wall on 2 cores; this machine's reference Python loop (1e7 additions): {ref:.2f} s")
    print(f"straightforward least squares through the solver (estimated): {est:.0f} s; "
          f"ratio {est / wall:.0f}x")
    for m, md in diag.machines.items():
        print(f"  {m}: best_effect = {md.best_effect}, gain = {md.gain}")
    # on shared cores the wall time is inflated by other jobs; the CPU total bounds the wall
    # time on 2 free cores from above (it is the time on ONE free core)
    assert min(wall, cpu_all) < TARGET_S, f"diagnose took {wall:.1f} s wall, {cpu_all:.1f} s CPU"
