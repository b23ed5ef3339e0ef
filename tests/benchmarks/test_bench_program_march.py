"""Benchmark: an 8 s valve program played into an impacting model, compiled march vs LSODA.

The schedule's verification on the model fitted to the thesis's data integrates the variable
machine with a crank-link clearance (gap 0.125 in, contact 3e5 lb/in: the fit's values) under
two valve programs at 408 cpm (the schedule's and the naive one, one batch), after a pre-roll.
Measured in the same run: the compiled march (:mod:`shakerctl.solvers.program_march`) and the
straightforward alternative, python-control's ``input_output_response`` of the same equations
(LSODA at the rtol 1e-7 the verification used), with the wall time of each and their ratio.
The model is chaotic at this gap (its strokes are medians over cycles): the two traces part
after a few revolutions, so the readings are compared by their medians, not point by point.
Run: ``python -m pytest tests/benchmarks/test_bench_program_march.py -s``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from shakerctl.analyses.schedule.envelope import damping_and_slope
from shakerctl.analyses.schedule.extended import coefficient_table
from shakerctl.analyses.schedule.realisation import lpv_realisation
from shakerctl.effects import Clearance
from shakerctl.model.scenario import MeasurementModel, load_scenario
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers.build import build_model
from shakerctl.solvers.integrators import simulate_model
from shakerctl.solvers.steady import linear_guess
from shakerctl.solvers.timedomain import Drive, SpeedRamp, extended_system, revolution_pp, simulate


def test_program_march_against_lsoda() -> None:
    sc = load_scenario()
    plant = sc.variable.plant(68.0, 0.0)
    om = float(cpm_to_rad_s(408.0))
    period = 2.0 * math.pi / om
    knots = np.linspace(0.0, 8.0, 33)
    thetas = np.stack([np.linspace(20.0, 60.0, 33), np.clip(np.linspace(15.0, 65.0, 33), 0, 90)])
    c0 = damping_and_slope(thetas[:, 0], sc.variable.valve)[0]
    model = build_model([plant] * 2, c0, Clearance(0.125, 3e5))
    real = lpv_realisation(plant.network, plant.assembly())
    table = coefficient_table(model, real, sc.variable.valve, np.array([om]), 9001)
    x0 = np.asarray(linear_guess(model, np.full(2, om), MeasurementModel())["state0"],
                    float).ravel()
    n = int(8.0 / period)
    t_eval = np.linspace(0.0, n * period, n * 128 + 1)
    drive = Drive(SpeedRamp.constant(om), knots, thetas)
    simulate_model(model, table, drive, x0, t_eval[:129], pre_roll_s=period)  # compiled once
    t0 = time.perf_counter()
    fast = simulate_model(model, table, drive, x0, t_eval, pre_roll_s=1.0)
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = simulate(extended_system(model, table), drive, x0, t_eval, method="LSODA", rtol=1e-7,
                   atol=1e-9, pre_roll_s=1.0)
    t_ref = time.perf_counter() - t0
    med = [float(np.median(revolution_pp(r.outputs[0], 128))) for r in (fast, ref)]
    print(f"\n8 s program, 2 members, impacting link: march {t_fast:.3f} s, "
          f"python-control LSODA {t_ref:.1f} s, ratio {t_ref / t_fast:.0f}x; median stroke "
          f"{med[0]:.4f} vs {med[1]:.4f} in")
    assert abs(med[0] / med[1] - 1.0) < 0.02
