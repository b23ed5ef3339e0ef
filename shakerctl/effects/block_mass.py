"""The added blocks' effective mass: the steel blocks count at the clamp as ``s W / g``.

The thesis simulated the tree limb's effective mass by "steel blocks ... clamped to the beam as
close as possible to the boom clamp" (Kramer (1967), Test Apparatus) and adds their whole mass
``W / g`` to the beam-side body (M2 = 0.443 -> 0.508 with 35 lb on the constant machine,
M3 = 0.272 -> 0.363 on the variable one; Theoretical Analysis).  The blocks sit beside the
clamp, not at it: on the cantilever 2 x 4 (its free length ``L`` from the clamp to the fixed end
is 72-88 in for K = 68-38 lb/in, ``K = 3 E I / L^3`` with ``E = 1.6e6`` psi, ``I = 5.36`` in^4)
a block whose centre is ``d`` in from the clamp moves by the static deflection shape
``phi = (3 xi^2 - xi^3) / 2`` (``xi = 1 - d / L``) times the clamp's motion, so its kinetic
energy counts as ``phi^2 W / g`` at the clamp: ``d = 3-8`` in gives ``phi^2 = 0.79-0.92``.  The
clamps that hold the blocks, weighed with them or not, move the factor either way.  The effect
changes the beam-side body's mass of every configuration with blocks (the configuration's
network, :meth:`Effect.extend_configuration`)::

    M_beam' = M_beam + (s - 1) W / g

It stays linear; ``s = 1`` is the baseline exactly and a configuration without blocks is
unchanged.  Range: 0.6-1.3 of interest (blocks up to 10 in from the clamp, or clamp hardware
up to 30 % of their weight), fitted within 0.3-1.6.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Test Apparatus; Theoretical Analysis (the masses M2, M3 with and without the added weight).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

from shakerctl.effects.base import Effect, Slot, register
from shakerctl.model.network import Network
from shakerctl.model.parameter import Parameter
from shakerctl.model.params import added_mass_lb_s2_in


@register
@dataclass(frozen=True)
class BlockMass(Effect):
    """The added blocks' mass at the clamp scaled by ``block_mass_scale``."""

    block_mass_scale: float = 0.88

    name: ClassVar[str] = "block_mass"
    slot: ClassVar[Slot] = "mass"
    linear: ClassVar[bool] = True
    in_network: ClassVar[bool] = True
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("block_mass_scale", 0.88, 0.3, 1.6, (0.6, 1.3), log=False, nodes=6),)

    def is_off(self) -> bool:
        return self.block_mass_scale == 1.0

    def extend_configuration(self, network: Network, added_weight_lb: float) -> Network:
        if self.is_off() or added_weight_lb == 0.0:
            return network
        extra = (float(self.block_mass_scale) - 1.0) * added_mass_lb_s2_in(added_weight_lb)
        # the body the blocks are clamped to (the beam's, where no body is marked)
        target = next((b.name for b in network.bodies if b.carries_added_weight), network.beam)
        bodies = tuple(replace(b, mass_lb_s2_in=b.mass_lb_s2_in + extra)
                       if b.name == target else b for b in network.bodies)
        return replace(network, bodies=bodies)
