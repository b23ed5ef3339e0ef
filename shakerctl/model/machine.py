"""A machine of a scenario: its network, its valve law, its test configurations.

Every machine is a lumped network (:mod:`.network`): the thesis's two machines, which the
scenario loader builds from their ``[constant]`` and ``[variable]`` tables
(:mod:`.kramer`), as much as a user's ``[machines.NAME]`` -- a housing on a compliant hitch,
the cylinder between housing and slide.  A :class:`Configuration` is one test point's
network with its beam spring and added weight, from which every model is derived.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from shakerctl.model.assembly import Assembly, assemble, body_polynomials
from shakerctl.model.network import Network, Spring, StructuralDamping
from shakerctl.model.params import ValveParams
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
    """One test configuration of a machine: its network with a beam spring and an added
    weight (clamped to the body marked ``carries_added_weight``).

    Parameters
    ----------
    machine
        the machine's name in its scenario.
    network
        its bodies and elements.
    k
        the beam spring ``K``, lb/in.
    added_weight_lb
        the steel blocks of the configuration, lb.
    """

    machine: str
    network: Network
    k: float
    added_weight_lb: float = 0.0

    @property
    def crank_throw_in(self) -> float:
        return self.network.crank_throw_in

    def assembly(self) -> Assembly:
        """The configuration's equations (:func:`shakerctl.model.assembly.assemble`)."""
        return assemble(self.network, self.k, self.added_weight_lb)

    def response(self) -> Polynomials:
        """The beam's displacement per unit crank displacement: polynomials in ``s`` and the
        valve's coefficient (:func:`shakerctl.model.assembly.body_polynomials`)."""
        return body_polynomials(self.assembly(), self.network.beam)

    def with_network(self, network: Network) -> Configuration:
        """The same test point on another network (an effect's elements, another mass)."""
        return replace(self, network=network)


def _beam_spring(network: Network) -> Spring | None:
    """The configuration's beam spring (``stiffness_lb_in`` unset), None without one."""
    return next((e for e in network.elements
                 if isinstance(e, Spring) and e.stiffness_lb_in is None), None)


def beam_damping_element(network: Network) -> StructuralDamping | None:
    """The structural damping parallel to the configuration's beam spring, None without one."""
    spring = _beam_spring(network)
    if spring is None:
        return None
    return next((e for e in network.elements if isinstance(e, StructuralDamping)
                 and {e.a, e.b} == {spring.a, spring.b}), None)


def with_beam_damping_ratio(network: Network, ratio: float) -> Network:
    """``network`` with the structural damping of its beam spring at ``ratio`` of critical
    (added parallel to the spring where the network has none).

    Raises
    ------
    ValueError
        The network has no configuration spring (``stiffness_lb_in`` unset) to damp.
    """
    old = beam_damping_element(network)
    if old is not None:
        new = replace(old, damping_ratio=float(ratio))
        return replace(network, elements=tuple(new if e is old else e
                                               for e in network.elements))
    spring = _beam_spring(network)
    if spring is None:
        raise ValueError("the network has no beam spring (a spring without stiffness_lb_in)")
    return replace(network, elements=(*network.elements, StructuralDamping(
        "beam damping", spring.a, spring.b, float(ratio))))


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

    @property
    def valve_law(self) -> ValveParams:
        """The valve law of the machine's valve dashpot.

        Raises
        ------
        ValueError
            The machine has no valve dashpot.
        """
        if self.valve is None:
            raise ValueError(f"machine {self.name!r} has no valve dashpot")
        return self.valve

    @property
    def beam_damping_ratio(self) -> float:
        """The damping ratio of the beam's structural damping (0 without one)."""
        el = beam_damping_element(self.network)
        return 0.0 if el is None else float(el.damping_ratio)

    def with_beam_damping_ratio(self, ratio: float) -> NetworkMachine:
        """The machine with its beam's structural damping at ``ratio`` of critical
        (:func:`with_beam_damping_ratio`)."""
        return replace(self, network=with_beam_damping_ratio(self.network, ratio))

    def plant(self, spring_lb_in: float, added_weight_lb: float = 0.0) -> Configuration:
        """One test configuration (the beam spring and the added weight)."""
        return Configuration(self.name, self.network, float(spring_lb_in),
                             float(added_weight_lb))

    def response(self, spring_lb_in: float, added_weight_lb: float = 0.0) -> Polynomials:
        """The beam's displacement per unit crank displacement of a configuration: polynomials
        in ``s`` and the valve's damping coefficient."""
        return self.plant(spring_lb_in, added_weight_lb).response()
