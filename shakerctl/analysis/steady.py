"""Periodic steady state of the (possibly nonlinear) shaker model, as the thesis measured it.

Public API (D: the diagnosis codes against these):

* :func:`steady_state` -- one point -> :class:`SteadyState` (readings + one period of signals);
* :func:`steady_states` -- many points at once (vectorised; what a fit calls) ->
  :class:`SteadyReadings` (arrays of readings);
* :func:`simulate_bruteforce` -- plain time integration of :func:`nlsys` with python-control's
  ``input_output_response`` until the transient has died, readings from the last cycles
  (median over cycles); independent of the fast solver, for checks and test-data generation;
* :func:`nlsys` -- the full model as a ``control.NonlinearIOSystem`` (``updfcn(t, x, u,
  params)``; no inputs: the crank is a prescribed motion, its speed the parameter
  ``params["freq_cpm"]``).

Arguments shared by all of them:

plant
    :class:`shakerctl.model.params.Plant` (``machine.plant(spring, added_weight)``); its
    ``c_beam`` (from the scenario's ``beam_damping_ratio``) is in every model.
freq_cpm
    crank speed, cycles per minute.
damping_lb_s_in
    the per-angle damper coefficient of the variable machine, ``None`` for the constant one.
    Under ``orifice_quadratic`` it is ``c2`` in lb-s^2/in^2 (force ``c2 v|v|``); under every
    other effect (and the baseline) the viscous ``C`` in lb-s/in (force ``C v``; with
    ``coulomb_friction`` plus the dry friction, with ``fluid_compliance`` in series with the
    hydraulic spring).  See :attr:`shakerctl.effects.base.Effect.damping_meaning`.
effect
    ``None`` (baseline), one :class:`~shakerctl.effects.base.Effect`, or a tuple of effects
    filling different slots (kinematics / link / damper).
measurement
    :class:`shakerctl.model.scenario.MeasurementModel`.

Readings (the measurement model): ``stroke_pp_in`` is the peak-to-peak beam (clamp)
displacement over the steady-state period; ``accel_0p_in_s2`` the largest ``|a|`` of the beam
acceleration after the 2nd-order low-pass at ``measurement.accel_lowpass_hz`` (damping ratio
``accel_lowpass_damping_ratio``); ``accel_0p_raw_in_s2`` the same without the filter.  When the
steady state is not periodic (clearance can be chaotic) the readings are medians over cycles.
Readings are NOT quantised or noised here (that is the data generator's job).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.effects.base import Effect
from shakerctl.model.params import Plant
from shakerctl.model.scenario import MeasurementModel

EffectArg = Effect | Sequence[Effect] | None
FArray = NDArray[np.float64]


@dataclass(frozen=True)
class SteadyState:
    """Steady state at one point: the readings and one period of the signals.

    ``t`` is one period (``n`` samples, end point excluded, starting at crank phase 0, i.e.
    ``u = R sin(w t)``); ``x_beam`` (in), ``a_beam`` (raw, in/s^2) and ``a_beam_filtered``
    (through the measurement low-pass) are sampled at ``t`` (for a non-periodic steady state:
    the cycle whose readings are closest to the medians).  ``v_rel_amp_in_s`` is half the
    peak-to-peak piston velocity relative to the cylinder (``nan`` for the constant machine):
    the ``V`` of :meth:`OrificeQuadratic.c2_for`.  ``method`` is ``"frequency-domain"``,
    ``"shooting"``, ``"cycles-median"`` or ``"bruteforce"``; ``n_cycles`` the number of cycles
    the readings are medians over (1 when periodic).
    """

    freq_cpm: float
    stroke_pp_in: float
    accel_0p_in_s2: float
    accel_0p_raw_in_s2: float
    t: FArray
    x_beam: FArray
    a_beam: FArray
    a_beam_filtered: FArray
    v_rel_amp_in_s: float = float("nan")
    periodic: bool = True
    method: str = "frequency-domain"
    n_cycles: int = 1
    extra: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        return {"freq_cpm": self.freq_cpm, "stroke_pp_in": self.stroke_pp_in,
                "accel_0p_in_s2": self.accel_0p_in_s2,
                "accel_0p_raw_in_s2": self.accel_0p_raw_in_s2,
                "v_rel_amp_in_s": self.v_rel_amp_in_s, "periodic": self.periodic,
                "method": self.method, "n_cycles": self.n_cycles}


@dataclass(frozen=True)
class SteadyReadings:
    """Readings at many points (arrays of shape ``(n_points,)``), see :class:`SteadyState`."""

    freq_cpm: FArray
    stroke_pp_in: FArray
    accel_0p_in_s2: FArray
    accel_0p_raw_in_s2: FArray
    v_rel_amp_in_s: FArray
    periodic: NDArray[np.bool_]
    method: tuple[str, ...]

    def summary(self) -> dict[str, Any]:
        return {"freq_cpm": self.freq_cpm.tolist(), "stroke_pp_in": self.stroke_pp_in.tolist(),
                "accel_0p_in_s2": self.accel_0p_in_s2.tolist(),
                "accel_0p_raw_in_s2": self.accel_0p_raw_in_s2.tolist(),
                "periodic": self.periodic.tolist(), "method": list(self.method)}


def steady_state(plant: Plant, freq_cpm: float, damping_lb_s_in: float | None,
                 effect: EffectArg, measurement: MeasurementModel) -> SteadyState:
    """Periodic steady state at one point (fast solver; see the module docstring).

    Linear models (baseline, ``rod_kinematics``, ``fluid_compliance``): exact superposition of
    the harmonics of the crank motion through the closed-form FRF and the low-pass.  Nonlinear
    models: shooting (Newton on the period map, batched RK4), fallback to many cycles and
    medians when no stable periodic orbit is found.
    """
    raise NotImplementedError


def steady_states(plants: Plant | Sequence[Plant], freq_cpm: ArrayLike,
                  damping_lb_s_in: ArrayLike | None, effect: EffectArg,
                  measurement: MeasurementModel) -> SteadyReadings:
    """Readings at many points at once (vectorised over points; use this inside fits).

    ``plants`` is one plant for all points or one per point (same machine); ``freq_cpm`` and
    ``damping_lb_s_in`` broadcast to the number of points (``damping`` ``None`` for the
    constant machine).  Repeated calls with nearby parameters are warm-started from the
    previous periodic solutions (a small module cache), so a fit's finite differences are cheap.
    """
    raise NotImplementedError


def simulate_bruteforce(plant: Plant, freq_cpm: float, damping_lb_s_in: float | None,
                        effect: EffectArg, measurement: MeasurementModel,
                        seconds: float | None = None, cycles: int = 6,
                        samples_per_cycle: int = 400, rtol: float = 1e-8,
                        method: str = "RK45") -> SteadyState:
    """Brute-force steady state: ``control.input_output_response`` of :func:`nlsys`.

    Integrates from the baseline (linear) steady state for ``seconds`` (default: long enough
    for the slowest linear mode to decay by ~1e-5, at least 4 s) with ``solve_ivp(method,
    rtol)``, then takes the readings cycle by cycle over the last ``cycles`` crank periods and
    reports their medians (``periodic`` when they agree within 1e-3).  The low-pass filter is
    integrated as two extra states.  Slow (seconds per point): for checks and test data.
    """
    raise NotImplementedError


def nlsys(plant: Plant, damping_lb_s_in: float | None, effect: EffectArg,
          measurement: MeasurementModel, freq_cpm: float = float("nan")
          ) -> control.NonlinearIOSystem:
    """The full (nonlinear) model as a python-control system, ``updfcn(t, x, u, params)``.

    No inputs; parameter ``params["freq_cpm"]`` (default ``freq_cpm``) sets the crank speed and
    ``u(t)`` follows the effect's kinematics.  Outputs ``["x_beam", "a_beam",
    "a_beam_filtered", "u", "v_rel"]``.  States (names on the system): the mechanical states
    of the model (``x_beam``/``v_beam`` etc., plus the housing when the link has clearance and
    the hydraulic spring deflection with ``fluid_compliance``) and the two low-pass states.
    """
    raise NotImplementedError
