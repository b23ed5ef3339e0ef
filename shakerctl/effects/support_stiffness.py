"""Extra stiffness to ground at the beam's body: the boom's suspension or the clamp's restraint.

The thesis's simulated limb is a beam spring ``K`` (38-68 lb/in, Kramer (1967) Table 1) at the
clamp.  Anything else that holds the beam-side body to ground -- the boom's suspension on the
tractor, the clamp's restraint on the stroke stand -- acts as a spring ``k_s`` in parallel with
``K``, an element of the network (:class:`shakerctl.model.network.Spring` from the beam's body to
ground)::

    K_total = K + k_s

It stays linear (the exact frequency-domain steady state applies) and moves the beam's mode:
``w_n^2 = (K + k_s) / M`` with the rigid machine's mass ``M``.  Range: the restraint is a
fraction of the beam spring, up to its size (1-40 lb/in of interest; fitted within
0.1-200 lb/in); ``k_s = 0`` is the baseline exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

from shakerctl.effects.base import Effect, Slot, register
from shakerctl.model.network import GROUND, Network, Spring
from shakerctl.model.parameter import Parameter


@register
@dataclass(frozen=True)
class SupportStiffness(Effect):
    """A spring ``support_stiffness_lb_in`` (lb/in) from the beam's body to ground."""

    support_stiffness_lb_in: float = 6.3

    name: ClassVar[str] = "support_stiffness"
    slot: ClassVar[Slot] = "support"
    linear: ClassVar[bool] = True
    in_network: ClassVar[bool] = True
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("support_stiffness_lb_in", 6.32, 0.1, 200.0, (1.0, 40.0), nodes=8),)

    def is_off(self) -> bool:
        return self.support_stiffness_lb_in == 0.0

    def extend(self, network: Network) -> Network:
        if self.is_off():
            return network
        spring = Spring("support", network.beam, GROUND, float(self.support_stiffness_lb_in))
        return replace(network, elements=(*network.elements, spring))
