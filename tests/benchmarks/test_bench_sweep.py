"""Benchmark: the vectorised sweep against one python-control call per damping value.

Run: ``python -m pytest tests/benchmarks/test_bench_sweep.py -s``

Grid: 1001 frequencies x 250 damping values x 2 added weights x 2 springs = 1,001,000 points,
variable machine.  The straightforward alternative builds ``statespace(plant, C)`` and calls
``control.frequency_response`` once per damping value and configuration (1000 calls of 1001
frequencies), then takes stroke, acceleration and phase from the response.  Both produce the
same numbers (checked); the printed ratio is measured in the same run.
Targets: >= 100x the loop and >= 1.2e7 points per second.
"""

from __future__ import annotations

import time

import control
import numpy as np

from shakerctl.analyses.sweep import run_sweep
from shakerctl.model.linear import statespace
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s

FREQ = np.linspace(100.0, 800.0, 1001)
DAMPING = np.geomspace(0.2, 50.0, 250)
WEIGHTS = (0.0, 35.0)
SPRINGS = (52.0, 68.0)


def _loop(machine) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    om = cpm_to_rad_s(FREQ)
    shape = (len(SPRINGS), len(WEIGHTS), len(DAMPING), len(FREQ))
    stroke, accel, phase = np.empty(shape), np.empty(shape), np.empty(shape)
    for i, k in enumerate(SPRINGS):
        for j, w in enumerate(WEIGHTS):
            plant = machine.plant(k, w)
            r = plant.crank_throw_in
            for m, c in enumerate(DAMPING):
                resp = control.frequency_response(statespace(plant, float(c)), om)
                h = np.asarray(resp.complex)[0, 0]  # x_beam / u
                stroke[i, j, m] = 2 * r * np.abs(h)
                accel[i, j, m] = r * om**2 * np.abs(h)
                phase[i, j, m] = np.angle(h, deg=True)
    return stroke, accel, phase


def test_bench_sweep() -> None:
    sc = load_scenario()
    n = len(FREQ) * len(DAMPING) * len(WEIGHTS) * len(SPRINGS)
    assert n >= 1_000_000
    run_sweep(sc.variable, FREQ[:10], SPRINGS, WEIGHTS, damping_lb_s_in=DAMPING[:3])  # warm-up
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        res = run_sweep(sc.variable, FREQ, SPRINGS, WEIGHTS, damping_lb_s_in=DAMPING)
        times.append(time.perf_counter() - t0)
    t_vec = min(times)
    t0 = time.perf_counter()
    stroke, accel, phase = _loop(sc.variable)
    t_loop = time.perf_counter() - t0
    np.testing.assert_allclose(res.stroke_pp_in, stroke, rtol=1e-9)
    np.testing.assert_allclose(res.accel_0p_in_s2, accel, rtol=1e-9)
    dph = (res.phase_deg - phase + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(dph)) < 1e-6
    rate_vec, rate_loop = n / t_vec, n / t_loop
    ratio = t_loop / t_vec
    print(f"\nsweep benchmark: {n:,} points ({len(SPRINGS)} springs x {len(WEIGHTS)} weights x "
          f"{len(DAMPING)} damping x {len(FREQ)} freq)")
    print(f"  vectorised run_sweep : {t_vec * 1e3:8.1f} ms  {rate_vec:12.3e} points/s "
          f"(best of {len(times)}; median {np.median(times) * 1e3:.1f} ms)")
    print(f"  python-control loop  : {t_loop * 1e3:8.1f} ms  {rate_loop:12.3e} points/s "
          f"({len(SPRINGS) * len(WEIGHTS) * len(DAMPING)} frequency_response calls)")
    print(f"  ratio                : {ratio:8.1f} x   (targets: >= 100 x, >= 1.2e7 points/s)")
    assert ratio >= 100, f"vectorised sweep only {ratio:.0f}x the loop"
    assert rate_vec >= 1.2e7, f"vectorised sweep {rate_vec:.2e} points/s"
