"""Oil/air compressibility: a hydraulic spring in series with the valve's dashpot (Maxwell).

The damper force ``F`` on the rod M3 (minus on the slide M2) passes through a spring ``k_h``
(``hydraulic_stiffness_lb_in``) and the dashpot ``C``; with ``s`` the spring's deflection::

    F = k_h s,       s' = (x2' - x3') - F / C

The model stays linear: in the frequency domain the dashpot ``C`` of Kramer (1967), Eq. 10 and
14-15, is replaced by the complex impedance ``Z(jw) = C k_h / (k_h + jw C)`` (exact), and
``k_h -> inf`` gives ``Z = C``, the baseline.  The extra state ``s`` appears in the time-domain
model (:func:`shakerctl.solvers.steady.nlsys`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.effects.base import Effect, Slot, register
from shakerctl.model.parameter import Parameter


@register
@dataclass(frozen=True)
class FluidCompliance(Effect):
    """Hydraulic spring ``hydraulic_stiffness_lb_in`` in series with ``C``."""

    hydraulic_stiffness_lb_in: float = 1800.0

    name: ClassVar[str] = "fluid_compliance"
    slot: ClassVar[Slot] = "damper"
    linear: ClassVar[bool] = True
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("hydraulic_stiffness_lb_in", 1790.0, 100.0, 4.0e4, (800.0, 4000.0), nodes=8,
                  per_point=True),)

    def is_off(self) -> bool:
        return math.isinf(self.hydraulic_stiffness_lb_in)

    def impedance(self, omega: ArrayLike, damping_lb_s_in: ArrayLike) -> NDArray[np.complex128]:
        """``Z(jw) = C k_h / (k_h + jw C)`` (lb-s/in, complex), broadcasting."""
        return maxwell_impedance(omega, damping_lb_s_in, self.hydraulic_stiffness_lb_in)


def maxwell_rates(v_rel: ArrayLike, s: ArrayLike, k_h: ArrayLike, c: ArrayLike
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The Maxwell element's force and its spring's deflection rate:
    ``F = k_h s``, ``s' = v_rel - F / C`` (the time-domain law; see the module docstring)."""
    force = np.asarray(np.asarray(k_h) * np.asarray(s))
    return force, np.asarray(np.asarray(v_rel) - force / np.asarray(c))


def maxwell_impedance(omega: ArrayLike, c: ArrayLike, k_h: float) -> NDArray[np.complex128]:
    c = np.asarray(c, dtype=float)
    if math.isinf(k_h):
        return np.asarray(c + 0j * np.asarray(omega))
    return np.asarray(c * k_h / (k_h + 1j * np.asarray(omega, dtype=float) * c))
