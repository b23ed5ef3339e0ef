"""The stroke envelope with fluid compliance: a Maxwell element in place of the valve's dashpot.

:class:`shakerctl.effects.fluid_compliance.FluidCompliance` puts a hydraulic spring ``k_h`` in
series with the dashpot ``C`` of Kramer (1967), Eq. 14-15 (a Maxwell element).  The force
``F`` through the series pair acts on the rod M3 and (minus) on the slide M2, and the spring's
deflection ``s = F / k_h`` obeys ``s' = (x2' - x3') - F / C`` (the layout of
:mod:`shakerctl.analysis.dynamics`, whose last state is ``s``).  With ``C(t)`` a parameter the
model stays linear in the state, so the envelope machinery of :mod:`.envelope` applies to the
4-state velocity-level realisation ``q = [pi, x3, v3, F]``, ``pi = Mt x2' - M1 u'``, input
``u'``::

    pi' = -F,                      v2 = (pi + M1 u') / Mt
    x3' = v3
    v3' = (F - c_b v3 - K x3) / M3
    F'  = k_h (v2 - v3) - (k_h / C) F

No state contains ``C``, so a moving valve is exact: ``A(C) = A0 + (1/C) A1`` and ``B``
(only through ``v2`` in the last row) does not depend on ``C``.  For a constant ``C`` its
steady state is the shared solver's, with the dashpot replaced by the impedance
``Z = C k_h / (k_h + jw C)`` (checked in the tests against
:func:`shakerctl.analysis.harmonic.beam_and_slide_frf` and
:func:`shakerctl.analysis.steady.steady_states`); ``k_h -> inf`` gives the 3-state
:class:`.envelope.VelocityModel` back.

Planning on it (measured, 0.3 -> 1.2 in in 4 s at 408 cpm, k_h = 800 lb/in): ``2 |Q_x3|``
at the knots misreads the gauge's per-revolution ``max - min`` by up to 0.013 in while the
stroke ramps (peak and trough straddle a point up to a quarter revolution off the middle; a
slow drift of the beam's mean enters ``|Q|``), which cost the SCP more than the naive
program's lag.  So this model predicts the revolution ``max - min`` itself
(:func:`.envelope.predict` with ``revolution``), on 8 envelope steps per half revolution:
0.3e-4 in rms against the extended simulation (1.2e-3 in max with 4 steps).  Only with knots
half a revolution apart (ramps up to :data:`.core.MAX_KNOTS` half revolutions); on longer
ramps (coarser knots) it falls back to ``2 |Q_x3|`` (0.3 -> 1.2 in in 25 s at 535 cpm:
rms_error_rel 6.8e-4, naive program 2.7e-4: both well inside the target).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from shakerctl.analysis.schedule.envelope import LpvEnvelope, VelocityModel
from shakerctl.effects.fluid_compliance import FluidCompliance
from shakerctl.model.params import Plant


@dataclass(frozen=True)
class MaxwellModel(LpvEnvelope):
    """Matrices of the Maxwell realisation: ``A = A0 + (1/C) A1``, ``B = b`` (constant)."""

    hydraulic_stiffness_lb_in: float
    n_states: ClassVar[int] = 4
    substeps_per_half_cycle: ClassVar[int] = 8
    revolution_stroke: ClassVar[bool] = True

    @classmethod
    def of(cls, plant: Plant, omega_rad_s: float, hydraulic_stiffness_lb_in: float
           ) -> MaxwellModel:
        if plant.m3 is None:
            raise ValueError("the valve schedule needs the variable machine")
        k_h = float(hydraulic_stiffness_lb_in)
        if not (k_h > 0.0 and math.isfinite(k_h)):
            raise ValueError(f"hydraulic stiffness must be positive and finite, got {k_h!r}")
        mt = plant.m1 + plant.m2
        m3, k, cb, m1 = plant.m3, plant.k, plant.c_beam, plant.m1
        a0 = np.array([[0.0, 0.0, 0.0, -1.0],
                       [0.0, 0.0, 1.0, 0.0],
                       [0.0, -k / m3, -cb / m3, 1.0 / m3],
                       [k_h / mt, 0.0, -k_h, 0.0]])
        a1 = np.zeros((4, 4))
        a1[3, 3] = -k_h
        b0 = np.array([0.0, 0.0, 0.0, k_h * m1 / mt])
        return cls(a0, a1, b0, float(omega_rad_s), float(plant.crank_throw_in), k_h)

    def matrices(self, damping: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        c = np.asarray(damping, dtype=float)
        a = self.a0 + (1.0 / c)[..., None, None] * self.a1
        return a, np.broadcast_to(self.b, (*c.shape, 4))


def maxwell_effect(effect: Any) -> FluidCompliance | None:
    """The fluid compliance when it is the only dynamic effect (planned on), else None."""
    if isinstance(effect, FluidCompliance):
        effs: Sequence[Any] = (effect,)
    else:
        effs = effect if isinstance(effect, Sequence) else ()
    if len(effs) == 1 and isinstance(effs[0], FluidCompliance) and not effs[0].is_off():
        return effs[0]
    return None


def planning_model(plant: Plant, omega_rad_s: float, effect: Any) -> LpvEnvelope:
    """Envelope model to plan on: the Maxwell realisation for a fluid compliance, else 3-state."""
    fc = maxwell_effect(effect)
    if fc is None:
        return VelocityModel.of(plant, omega_rad_s)
    return MaxwellModel.of(plant, omega_rad_s, fc.hydraulic_stiffness_lb_in)
