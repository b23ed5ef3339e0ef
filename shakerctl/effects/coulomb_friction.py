"""Dry (Coulomb) seal friction on the piston, in addition to the valve's viscous damping.

Damper force on the rod M3 (minus on the slide M2), ``v = x2' - x3'``::

    F = C v + F_c * tanh(v / v_eps),      v_eps = 0.05 in/s

Why regularise rather than switch between stick and slip: the relative velocities of a
working machine are 10-100 in/s (``R w`` = 70-110 in/s), so a band of 0.05 in/s changes the
force only within ~0.01 ms of each velocity reversal while slipping; while the true model
sticks, the regularised one creeps at ``|v| < v_eps * F_req / F_c <= v_eps``, i.e. by at most
``v_eps * T`` = 0.01 in per period at 325 cpm (< 1 % of any measured stroke, below the 1/32 in
reading) -- and the force law is smooth, so one integrator (fixed-step RK4 in the shooting
solver, adaptive RK45 in the brute-force check) handles slip, stick and the transitions
without event logic.  The cost is stiffness ``F_c / (v_eps m_r)`` (~1e4 1/s), which sets the
shooting solver's step.  ``friction_lb = 0`` is the baseline exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from shakerctl.effects.base import Effect, FArray, Slot, register
from shakerctl.model.parameter import Parameter

V_EPS_IN_S = 0.05


@register
@dataclass(frozen=True)
class CoulombFriction(Effect):
    """Seal friction force ``friction_lb`` (lb), on top of the viscous ``C``."""

    friction_lb: float = 60.0

    name: ClassVar[str] = "coulomb_friction"
    slot: ClassVar[Slot] = "damper"
    linear: ClassVar[bool] = False
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("friction_lb", 63.2, 2.0, 300.0, (40.0, 100.0), log=False, nodes=4,
                  per_point=True),)
    v_eps_in_s: ClassVar[float] = V_EPS_IN_S

    def is_off(self) -> bool:
        return self.friction_lb == 0.0

    def damper_force(self, v_rel: ArrayLike, coeff: ArrayLike) -> FArray:
        v = np.asarray(v_rel, dtype=float)
        return np.asarray(np.asarray(coeff) * v + self.friction_lb * np.tanh(v / V_EPS_IN_S))

    def equivalent_viscous(self, v_amp: ArrayLike, coeff: ArrayLike) -> FArray:
        """``C + 4 F_c / (pi V)`` (describing function of the dry friction)."""
        v = np.maximum(np.asarray(v_amp, dtype=float), 1e-9)
        return np.asarray(np.asarray(coeff) + 4.0 * self.friction_lb / (np.pi * v))

    def damper_slope(self, v_rel: ArrayLike, coeff: ArrayLike) -> FArray:
        v = np.asarray(v_rel, dtype=float)
        th = np.tanh(v / V_EPS_IN_S)
        return np.asarray(np.asarray(coeff) + self.friction_lb / V_EPS_IN_S * (1.0 - th**2))
