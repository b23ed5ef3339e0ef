"""An error of the crank's throw: the crank moves ``(1 + e) R sin wt`` instead of ``R sin wt``.

The thesis prints one throw for both machines (``R``, Kramer (1967), Design); an eccentric
bored off its nominal centre, wear of the crank pin's bushing or a throw measured to the
nearest 1/16 in make the true throw differ by a few percent.  The network's crank link keeps
its law; its throw is scaled (``crank_throw_in``), which scales every stroke and acceleration
of the linear model by the same factor -- unlike a gain of the acceleration chain, which
leaves the strokes alone.  Range: +/-5 % of interest (1/16 in on 2 in is 3 %), fitted within
+/-20 %; ``throw_scale = 1`` is the baseline exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

from shakerctl.effects.base import Effect, Slot, register
from shakerctl.model.network import Network
from shakerctl.model.parameter import Parameter


@register
@dataclass(frozen=True)
class CrankThrow(Effect):
    """The crank's throw scaled by ``throw_scale``."""

    throw_scale: float = 1.0

    name: ClassVar[str] = "crank_throw"
    slot: ClassVar[Slot] = "throw"
    linear: ClassVar[bool] = True
    in_network: ClassVar[bool] = True
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("throw_scale", 1.0, 0.8, 1.2, (0.95, 1.05), log=False, nodes=6),)

    def is_off(self) -> bool:
        return self.throw_scale == 1.0

    def extend(self, network: Network) -> Network:
        return replace(network, crank_throw_in=network.crank_throw_in * float(self.throw_scale))
