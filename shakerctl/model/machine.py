"""A machine described by its network (a scenario's ``[machines.NAME]``).

The thesis's two machines have parameter forms of their own
(:class:`~shakerctl.model.params.ConstantMachine`, :class:`~shakerctl.model.params.VariableMachine`,
whose :attr:`~shakerctl.model.params.Plant.network` gives their networks); any other layout --
a housing on a compliant hitch, the cylinder between housing and slide -- is a
:class:`NetworkMachine`: its network, and its valve law where it has a valve dashpot.
"""

from __future__ import annotations

from dataclasses import dataclass

from shakerctl.model.assembly import Assembly, assemble, body_polynomials
from shakerctl.model.network import Network
from shakerctl.model.params import ConstantMachine, Plant, ValveParams, VariableMachine
from shakerctl.model.polynomials import Polynomials


@dataclass(frozen=True)
class Grid:
    """The test grid of one machine: its beam springs, added weights, crank speeds and valve
    angles (the thesis's test points for its two machines)."""

    spring_lb_in: tuple[float, ...]
    added_weight_lb: tuple[float, ...]
    freq_cpm: tuple[float, ...]
    valve_deg: tuple[float, ...] = ()


@dataclass(frozen=True)
class Configuration:
    """One test configuration of a :class:`NetworkMachine`: its network with a beam spring and
    an added weight (the counterpart of :class:`~shakerctl.model.params.Plant`)."""

    machine: str  #: the machine's name in its scenario
    network: Network
    k: float  #: the beam spring, lb/in
    added_weight_lb: float = 0.0

    @property
    def crank_throw_in(self) -> float:
        return self.network.crank_throw_in

    def assembly(self) -> Assembly:
        """The configuration's equations (:func:`shakerctl.model.assembly.assemble`)."""
        return assemble(self.network, self.k, self.added_weight_lb)

    def response(self) -> Polynomials:
        """The beam's displacement per unit crank displacement (polynomials in ``s`` and the
        valve's coefficient)."""
        return body_polynomials(self.assembly(), self.network.beam)


@dataclass(frozen=True)
class NetworkMachine:
    """A shaker given as a lumped network.

    Parameters
    ----------
    name
        the machine's name in its scenario.
    network
        bodies and elements (validated).
    valve
        the valve law of its valve dashpot (``None``: the network has none).
    description
        a line of text for tables and reports.
    """

    name: str
    network: Network
    valve: ValveParams | None = None
    description: str = ""

    @property
    def has_valve(self) -> bool:
        return self.network.has_valve

    @property
    def crank_throw_in(self) -> float:
        return self.network.crank_throw_in

    def plant(self, spring_lb_in: float, added_weight_lb: float = 0.0) -> Configuration:
        """One test configuration (the beam spring and the added weight)."""
        return Configuration(self.name, self.network, float(spring_lb_in),
                             float(added_weight_lb))

    def response(self, spring_lb_in: float, added_weight_lb: float = 0.0) -> Polynomials:
        """The beam's displacement per unit crank displacement of a configuration: polynomials
        in ``s`` and the valve's damping coefficient."""
        return self.plant(spring_lb_in, added_weight_lb).response()


#: every kind of machine a scenario can hold
AnyMachine = ConstantMachine | VariableMachine | NetworkMachine
#: one configuration of any machine
AnyConfiguration = Plant | Configuration
