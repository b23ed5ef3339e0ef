"""Clearance (dead zone) in the crank link between the housing M1 and the boom/slide M2.

Kramer (1967) blames the constant machine's high accelerations on "clearance at the wrist pin
and/or main bearing".  With a total gap ``g`` the rigid constraint ``x2 - x1 = u`` of the
baseline (Kramer (1967), Eq. 1) becomes a contact law on the link error
``d = x2 - x1 - u``::

    p = d - g/2   (d >  g/2)        f = k_c p + c_c d'   while in contact (p != 0)
    p = d + g/2   (d < -g/2)        f = 0                 inside the gap
    p = 0         otherwise

``f`` acts on M1 as ``+f`` and on M2 as ``-f``; ``k_c`` is ``contact_stiffness_lb_in`` and the
contact damping ``c_c = 2 zeta_c sqrt(k_c m_r)`` with ``zeta_c = 0.05`` on the reduced mass
``m_r = M1 M2 / (M1 + M2)`` of the two bodies in contact (housing and boom/slide).  On any
network the law replaces the crank link between its ends ``a`` and ``b``:
``d = x_b - x_a - u`` and ``m_r`` the reduced mass the link sees.  The law is
Kelvin-Voigt (linear spring-damper while in contact): piecewise linear, so that with ``g = 0``
the link is a linear spring-damper and the model is linear; ``g -> 0, k_c -> inf`` is the
rigid baseline.  The housing becomes a separate degree of freedom.

Bounds.  ``g`` is the total play of the wrist pin and the main bearing: a plain bearing runs
new with a diametral clearance of about 0.001 in per inch of journal (the usual design rule),
some 0.002 in for the two bearings of a 1-in pin, and is worn out at a few times that.  The
range of interest, 0.01-0.1 in, spans worn to badly worn; 1/8 in, some 60 times a new pin's,
is the physical limit a fit may reach: a link with more play hammers itself apart (the lower
limit, 0.002 in, is the new bearings').  ``k_c`` (the bearings and the link in contact)
from 3e3 to 3e5 lb/in: a slender steel link of the machines' size (1 in^2, 10 in) is about
3e6 lb/in in tension, its bearings' local compliance brings it down by one to three orders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from shakerctl.effects.base import Effect, FArray, Slot, register
from shakerctl.model.parameter import Parameter

CONTACT_DAMPING_RATIO = 0.05


@register
@dataclass(frozen=True)
class Clearance(Effect):
    """Dead zone of total gap ``gap_in`` with contact stiffness ``contact_stiffness_lb_in``."""

    gap_in: float = 0.03
    contact_stiffness_lb_in: float = 3.0e4

    name: ClassVar[str] = "clearance"
    slot: ClassVar[Slot] = "link"
    linear: ClassVar[bool] = False
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("gap_in", 0.0316, 0.002, 0.125, (0.01, 0.10), nodes=5, per_point=True),
        Parameter("contact_stiffness_lb_in", 3.16e4, 3.0e3, 3.0e5, (1.0e4, 1.0e5), nodes=4,
                  per_point=True))
    contact_damping_ratio: ClassVar[float] = CONTACT_DAMPING_RATIO

    def is_off(self) -> bool:
        return self.gap_in == 0.0 and math.isinf(self.contact_stiffness_lb_in)

    def link_force(self, d: ArrayLike, d_dot: ArrayLike, c_contact: ArrayLike) -> FArray:
        """Contact force ``f`` (on the link's ``a`` end, ``-f`` on ``b``) for link error
        ``d`` and its rate."""
        return link_force(d, d_dot, self.gap_in, self.contact_stiffness_lb_in, c_contact)


def contact_damping(k_c: ArrayLike, reduced_mass_lb_s2_in: ArrayLike) -> FArray:
    """``c_c = 2 zeta_c sqrt(k_c m_r)`` (lb-s/in), ``m_r`` the reduced mass of the two bodies
    in contact."""
    return np.asarray(2.0 * CONTACT_DAMPING_RATIO * np.sqrt(
        np.asarray(k_c, float) * np.asarray(reduced_mass_lb_s2_in, float)))


def contact_mode_of(d: ArrayLike, half_gap: ArrayLike) -> NDArray[np.int8]:
    """``+1`` / ``-1`` in contact on either side of the gap, ``0`` inside it."""
    d = np.asarray(d, float)
    h = np.asarray(half_gap, float)
    return np.asarray((d > h).view(np.int8) - (d < -h).view(np.int8))


def contact_force(d: ArrayLike, d_dot: ArrayLike, mode: ArrayLike, half_gap: ArrayLike,
                  k_c: ArrayLike, c_c: ArrayLike) -> FArray:
    """The Kelvin-Voigt law within the contact mode ``mode`` (see the module docstring):
    ``k_c (d - mode g/2) + c_c d'`` in contact, 0 inside the gap.  Linear within a mode,
    which the solvers step mode by mode."""
    md = np.asarray(mode)
    return np.asarray((md != 0) * (np.asarray(k_c) * (np.asarray(d) - md * np.asarray(half_gap))
                                   + np.asarray(c_c) * np.asarray(d_dot)))


def link_force(d: ArrayLike, d_dot: ArrayLike, gap_in: ArrayLike, k_c: ArrayLike,
               c_c: ArrayLike) -> FArray:
    """Vectorised Kelvin-Voigt dead-zone law (see the module docstring)."""
    half = 0.5 * np.asarray(gap_in, dtype=float)
    return contact_force(d, d_dot, contact_mode_of(d, half), half, k_c, c_c)
