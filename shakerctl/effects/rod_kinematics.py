"""Finite connecting rod: the crank displacement is not a pure sinusoid.

Kramer (1967), Eq. 1 takes ``u = R sin(wt)`` (infinite rod).  With a rod of length ``L``
(slider-crank, phase measured so that the baseline is recovered for ``L -> inf``)::

    u(phi) = R sin(phi) + sqrt(L^2 - R^2 cos^2(phi)) - L,      phi = w t

    du/dphi   = R cos(phi) + R^2 sin(phi) cos(phi) / S,            S = sqrt(L^2 - R^2 cos^2 phi)
    d2u/dphi2 = -R sin(phi) + R^2 cos(2 phi) / S - R^4 sin^2(phi) cos^2(phi) / S^3

The model stays linear (only its input changes): the steady state is the superposition of the
harmonics of ``u`` through the baseline FRF.  The peak-to-peak crank stroke is still ``2R``,
but the higher harmonics (mostly the 2nd, ~ R^2/(4L)) raise the acceleration peaks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from shakerctl.effects.base import Effect, FArray, Slot, register, sinusoidal_crank
from shakerctl.model.parameter import Parameter


@register
@dataclass(frozen=True)
class RodKinematics(Effect):
    """Connecting rod of length ``rod_length_in`` (``inf``: the baseline sinusoid)."""

    rod_length_in: float = 7.0

    name: ClassVar[str] = "rod_kinematics"
    slot: ClassVar[Slot] = "kinematics"
    linear: ClassVar[bool] = True
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("rod_length_in", 6.93, 2.5, 60.0, (4.0, 12.0), nodes=8),)

    def is_off(self) -> bool:
        return math.isinf(self.rod_length_in)

    def crank(self, phase: ArrayLike, crank_throw_in: float) -> tuple[FArray, FArray, FArray]:
        return rod_crank(phase, crank_throw_in, self.rod_length_in)


def rod_crank(phase: ArrayLike, r: float, length: float) -> tuple[FArray, FArray, FArray]:
    """``(u, du/dphi, d2u/dphi2)`` of the slider-crank (module docstring)."""
    if math.isinf(length):
        return sinusoidal_crank(phase, r)
    if length <= r:
        raise ValueError(f"rod length {length} must exceed the crank throw {r}")
    ph = np.asarray(phase, dtype=float)
    s, c = np.sin(ph), np.cos(ph)
    sq = np.sqrt(length**2 - (r * c) ** 2)
    u = r * s + sq - length
    du = r * c + r**2 * s * c / sq
    d2u = -r * s + r**2 * (c**2 - s**2) / sq - r**4 * (s * c) ** 2 / sq**3
    return u, du, d2u
