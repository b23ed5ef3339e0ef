"""Machine parameters shared by every network: gravity, the added weight, the valve law.

Inch-pound-second units: masses in lb-s^2/in, springs in lb/in, damping in lb-s/in.  The
machines themselves are networks (:mod:`shakerctl.model.network`, :mod:`shakerctl.model.kramer`
for the thesis's two).
"""

from __future__ import annotations

from dataclasses import dataclass

G_IN_S2 = 386.088  #: standard gravity, in/s^2 (converts added weight in lb to mass in lb-s^2/in)


def added_mass_lb_s2_in(added_weight_lb: float) -> float:
    """Mass of an attached weight: ``W / g`` in lb-s^2/in."""
    return added_weight_lb / G_IN_S2


@dataclass(frozen=True)
class ValveParams:
    """Rotary metering valve: geometry and the calibrated damping law.

    Damping law (this project's, calibrated to Kramer (1967) Tables 5-6)::

        C(theta) = c_floor + c_orifice / (a(theta) + a_leak)^n

    where ``a`` is the open area as a fraction of one passage (overlap of two circles of
    diameter ``passage_diameter_in`` whose centres move apart linearly with the spool angle,
    closing at ``closed_deg``), ``n = 2`` is the turbulent-orifice exponent (pressure drop
    grows with 1/A^2), and ``a_leak`` keeps the closed-valve damping finite.
    """

    passage_diameter_in: float = 1.375
    closed_deg: float = 65.0
    c_floor_lb_s_in: float = 0.8
    c_orifice_lb_s_in: float = 0.014
    leak_area_frac: float = 0.022
    area_exponent: float = 2.0
    max_deg: float = 90.0
