"""The housing on the hitch: a spring from the housing to ground and the hitch's moving mass.

The thesis's two- and three-mass models leave the housing free (Kramer (1967), Theoretical
Analysis, Fig. 11 and 14: "the boom and housing were displaced in opposite directions").  The
housing with its crankshaft is carried by the supporting frame, which "incorporated a standard
three point tractor hitch" (Kramer (1967), The Constant Stroke Machine), and the tractor held
both machines in the tests (Test Apparatus: "a three point hitch tractor was used to mount and
power the shaking mechanism").  Whatever holds the housing to the tractor -- the hitch's lift
arms and top link, the frame's bolts, the tractor on its tyres -- is a spring ``k_h`` from the
housing to ground.  The part of the hitch that moves with the housing, a mass ``m_h``, is
bolted to it (the two move as one body:
the hitch's mass is added to the housing's body of the network), and the effect adds a
:class:`~shakerctl.model.network.Spring` ``hitch`` from the housing to ground::

    M1' = M1 + m_h,     spring k_h: housing -> ground

It stays linear (exact frequency-domain steady state).  Limits: ``k_h = 0, m_h = 0`` is the
baseline exactly; ``k_h -> infinity`` holds the housing still, so the crank drives the boom
(slide) by the full throw -- the rigid model of a housing fixed to ground (constant machine:
stroke ``2 R`` at every frequency).

Range: the spring matters where it is comparable to the housing's inertia at the shaking
speeds, ``M1 w^2 = 0.268 (34-63 rad/s)^2 = 310-1060 lb/in`` (325-600 cpm); a tractor's
three-point hitch held sideways by its check chains and a tractor on its tyres are springs of
a few hundred to a few thousand lb/in, so 20-5000 lb/in is of interest (fitted within
2-50000 lb/in, log).  The moving mass is a fraction of the frame and hitch links, up to the
housing's own (103 lb): 0.005-0.3 lb-s^2/in of interest (fitted within 0.0005-1.0, log).

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
The Constant Stroke Machine; Test Apparatus; Theoretical Analysis, Fig. 11 and 14.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

from shakerctl.effects.base import Effect, Slot, register
from shakerctl.model.network import GROUND, Network, Spring
from shakerctl.model.parameter import Parameter


@register
@dataclass(frozen=True)
class Hitch(Effect):
    """A spring ``hitch_stiffness_lb_in`` (lb/in) from the housing to ground and the hitch's
    moving mass ``hitch_mass_lb_s2_in`` (lb-s^2/in) carried by the housing."""

    hitch_stiffness_lb_in: float = 316.0
    hitch_mass_lb_s2_in: float = 0.0387

    name: ClassVar[str] = "hitch"
    slot: ClassVar[Slot] = "hitch"
    linear: ClassVar[bool] = True
    in_network: ClassVar[bool] = True
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("hitch_stiffness_lb_in", 316.0, 2.0, 50000.0, (20.0, 5000.0), nodes=6),
        Parameter("hitch_mass_lb_s2_in", 0.0387, 0.0005, 1.0, (0.005, 0.3), nodes=4))

    def is_off(self) -> bool:
        return self.hitch_stiffness_lb_in == 0.0 and self.hitch_mass_lb_s2_in == 0.0

    def extend(self, network: Network) -> Network:
        if self.is_off():
            return network
        housing = network.crank.a
        bodies = tuple(replace(b, mass_lb_s2_in=b.mass_lb_s2_in + float(self.hitch_mass_lb_s2_in))
                       if b.name == housing else b for b in network.bodies)
        spring = Spring("hitch", housing, GROUND, float(self.hitch_stiffness_lb_in))
        return replace(network, bodies=bodies, elements=(*network.elements, spring))
