"""Benchmark: valve schedule for an 8 s ramp at 535 cpm (target: solve < 1 s on 2 cores).

Measured in the same run: the naive program (steady-state inversion + slew clipping) and a
straightforward alternative, the same nonlinear program handed to scipy's SLSQP with the
envelope model's exact gradient (no convexification; capped at 40 iterations to keep the
benchmark short on shared cores, its cost at the cap is printed).  Times are wall clock and
process CPU (the cores are shared, so wall time can be inflated by other jobs).  Run:
``python -m pytest tests/benchmarks/test_bench_schedule.py -s``.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import minimize

from shakerctl.analyses.schedule import schedule
from shakerctl.analyses.schedule.envelope import LpvEnvelope, predict, steady_map
from shakerctl.analyses.schedule.program import (
    MU_RATE,
    MU_SMOOTH,
    _cost,
    naive_program,
    scp_program,
)
from shakerctl.analyses.schedule.realisation import configuration, lpv_realisation
from shakerctl.model.assembly import body_polynomials
from shakerctl.model.scenario import load_scenario
from shakerctl.model.units import cpm_to_rad_s

FREQ = 535.0
RATE = 30.0


def _problem(weight: float) -> tuple:  # noqa: ANN401
    sc = load_scenario()
    net, asm = configuration(sc.variable, 68.0, weight)
    om = float(cpm_to_rad_s(FREQ))
    env = LpvEnvelope(lpv_realisation(net, asm), om)
    g, pp = steady_map(body_polynomials(asm, net.beam), asm.crank_throw_in, sc.variable.valve,
                       om)
    lo, hi = float(pp[0]), float(pp[-1])
    h = np.pi / om
    t = np.arange(int(np.ceil(9.0 / h)) + 1) * h
    r = np.clip(lo + 0.1 * (hi - lo) + 0.8 * (hi - lo) * t / 8.0, lo, lo + 0.9 * (hi - lo))
    return sc.variable.valve, env, g, pp, h, r


def _slsqp(valve, env, r, h, x0):  # noqa: ANN001, ANN202
    n = r.size
    scale = float(r[-1])
    step = RATE * h
    d1 = np.diff(np.eye(n), axis=0)
    d2 = np.diff(np.eye(n), 2, axis=0)

    def fun(th: np.ndarray) -> tuple[float, np.ndarray]:
        run = predict(env, valve, th, h, with_jac=True)
        e = (run.pp_in - r) / scale
        grad = 2 * run.jac.T @ e / scale / n
        grad += 2 * MU_RATE * d1.T @ (d1 @ th) / step**2 / (n - 1)
        grad += 2 * MU_SMOOTH * d2.T @ (d2 @ th) / step**2 / (n - 2)
        return _cost(run.pp_in, th, r, scale, step), grad

    cons = [{"type": "ineq", "fun": lambda th: step - d1 @ th, "jac": lambda th: -d1},
            {"type": "ineq", "fun": lambda th: step + d1 @ th, "jac": lambda th: d1}]
    sol = minimize(fun, x0, jac=True, method="SLSQP", bounds=[(0.0, 90.0)] * n,
                   constraints=cons, options={"maxiter": 40, "ftol": 1e-12})
    return sol.x, float(sol.fun), int(sol.nit)


def test_bench_schedule_8s_535cpm() -> None:
    for weight in (0.0, 35.0):
        valve, env, g, pp, h, r = _problem(weight)
        step = RATE * h
        scale = float(r[-1])
        # warm-up (imports, cvxpy first compile)
        scp_program(env, valve, r[:20], h, step, naive_program(r[:20], g, pp, step))

        t0 = time.perf_counter()
        naive = naive_program(r, g, pp, step)
        t_naive = time.perf_counter() - t0
        rng = (float(np.interp(r[0] * 0.98, pp, g)), float(np.interp(r[0] * 1.02, pp, g)))
        t0, c0 = time.perf_counter(), time.process_time()
        res = scp_program(env, valve, r, h, step, naive, start_range=rng)
        t_scp = time.perf_counter() - t0 + t_naive
        c_scp = time.process_time() - c0
        t0, c0 = time.perf_counter(), time.process_time()
        th_sl, cost_sl, nit = _slsqp(valve, env, r, h, naive)
        t_sl = time.perf_counter() - t0
        c_sl = time.process_time() - c0
        cost_naive = _cost(predict(env, valve, naive, h).pp_in, naive, r, scale, step)
        print(f"\n[bench schedule] 8 s ramp, {FREQ:g} cpm, {weight:g} lb, {r.size} knots")
        print(f"  naive  : {t_naive * 1e3:8.2f} ms   model cost {cost_naive:.3e}")
        print(f"  SCP    : {t_scp * 1e3:8.2f} ms (cpu {c_scp * 1e3:7.1f})  model cost "
              f"{res.cost:.3e}  ({res.iterations} iterations, {res.solver})")
        print(f"  SLSQP  : {t_sl * 1e3:8.2f} ms (cpu {c_sl * 1e3:7.1f})  model cost "
              f"{cost_sl:.3e}  ({nit} iterations)")
        print(f"  ratio SLSQP / SCP time: {t_sl / t_scp:.1f}x;  SCP / naive time: "
              f"{t_scp / max(t_naive, 1e-9):.0f}x")
        assert t_scp < 5.0  # generous guard; the target (< 1 s) is reported, not asserted

    t0 = time.perf_counter()
    full = schedule((0.3, 1.2, 8.0), freq_cpm=FREQ)
    wall = time.perf_counter() - t0
    print(f"  schedule() end to end (solve + 2 verification sims): {wall:.2f} s; "
          f"solve_s {full.solve_s:.3f} s, simulate_s {full.simulate_s:.2f} s, "
          f"rms_rel {full.rms_error_rel:.4f} (naive {full.naive_stats.rms_error_rel:.4f})")
