"""The model as a python-control ``NonlinearIOSystem`` and its brute-force steady state.

This is the straightforward route (the thesis integrated 4 s at 1 ms; here the time-domain
simulator :mod:`shakerctl.solvers.timedomain`, ``control.input_output_response`` with adaptive
``solve_ivp``): integrate from an initial state
until the transient has died, then read the last cycles.  It shares the equations of motion
(:func:`shakerctl.solvers.dynamics.rhs`, called with a batch of one) with the fast solver but
nothing of its method: no shooting, no fixed step, the accelerometer's chain (the low-pass, and
a ``bracket`` effect's mount) integrated as ODE states, peaks read on a dense time grid of the
adaptive solution.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import control
import numpy as np

from shakerctl.effects.base import Effect
from shakerctl.model.machine import Configuration
from shakerctl.model.scenario import MeasurementModel
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers.build import build_model
from shakerctl.solvers.dynamics import FArray, Model
from shakerctl.solvers.measurement_states import AccelChain, measured_by
from shakerctl.solvers.timedomain import Drive, SpeedRamp, extended_system, simulate

EffectArg = Effect | Sequence[Effect] | None


def _model(plant: Configuration, damping_lb_s_in: float | None, effect: EffectArg) -> Model:
    damp = None if damping_lb_s_in is None else np.array([float(damping_lb_s_in)])
    return build_model([plant], damp, effect)


def make_nlsys(plant: Configuration, damping_lb_s_in: float | None, effect: EffectArg,
               measurement: MeasurementModel, freq_cpm: float = math.nan
               ) -> control.NonlinearIOSystem:
    """See :func:`shakerctl.solvers.steady.nlsys`; the measurement under the effect's
    (:func:`~shakerctl.solvers.measurement_states.measured_by`: a ``bracket`` effect's mount
    integrated as two more states)."""
    crank = SpeedRamp.constant(float(cpm_to_rad_s(freq_cpm)))
    return extended_system(_model(plant, damping_lb_s_in, effect), None,
                           measured_by(effect, measurement), crank)


def settle_seconds(plant: Configuration, damping_lb_s_in: float | None,
                   decay: float = 1e-3) -> float:
    """Time for the slowest mode of the linear (baseline) model to decay by ``decay``."""
    c = max(float(damping_lb_s_in or 1.0), 1e-3)
    model = build_model([plant], np.array([c]), None)
    a, _ = model.linear_matrices()
    poles = np.linalg.eigvals(a[:, :, 0])
    sigma = float(np.min(-poles.real[poles.real < -1e-9])) if np.any(poles.real < -1e-9) \
        else 0.05
    return math.log(1.0 / decay) / sigma


def bruteforce(plant: Configuration, freq_cpm: float, damping_lb_s_in: float | None,
               effect: EffectArg, measurement: MeasurementModel, x0_mech: FArray,
               seconds: float, cycles: int, samples_per_cycle: int, rtol: float,
               method: str) -> dict[str, Any]:
    """Integrate ``seconds`` (rounded to whole cycles), read the last ``cycles`` cycles."""
    sys = make_nlsys(plant, damping_lb_s_in, effect, measurement, freq_cpm)
    omega = float(cpm_to_rad_s(freq_cpm))
    period = 2.0 * math.pi / omega
    n_cyc = max(int(math.ceil(seconds / period)), cycles + 1)
    t_end = n_cyc * period
    t_eval: FArray = (n_cyc - cycles) * period + np.arange(
        cycles * samples_per_cycle + 1, dtype=np.float64) * (period / samples_per_cycle)
    t_eval[-1] = min(t_eval[-1], t_end)
    model = _model(plant, damping_lb_s_in, effect)
    chain = AccelChain.of(measured_by(effect, measurement))
    osc = max(omega, math.sqrt(float(model.kc[0] * model.inv_mr_link[0]))
              if model.clearance is not None else omega, chain.fastest_rad_s)
    x_mech = np.asarray(x0_mech, float)
    x0 = np.concatenate([x_mech, chain.initial(x_mech[model.beam_x],
                                               x_mech[model.beam_v]).ravel()])
    res = simulate(sys, Drive(SpeedRamp.constant(omega)), x0, t_eval, (0.0, t_end),
                   method=method, rtol=rtol, atol=1e-9,
                   max_step_s=min(period / 40.0, 0.6 / osc))
    return {"t": res.t_s, "y": res.outputs, "period": period, "omega": omega,
            "spc": samples_per_cycle}
