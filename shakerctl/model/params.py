"""Machine parameters as frozen dataclasses (inch-pound-second units).

Kramer (1967), "Theoretical Analysis": the constant-stroke (Wagco) machine is two masses and the
beam spring (Fig. 11); the variable-stroke machine is three masses with the cylinder-valve
dashpot between the slide and the piston rod (Fig. 14).  Masses are in lb-s^2/in, springs in
lb/in, damping in lb-s/in, the crank throw in in.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import ClassVar, Literal

from shakerctl.model.assembly import Assembly, assemble, body_polynomials
from shakerctl.model.network import (
    GROUND,
    Body,
    CrankLink,
    Dashpot,
    Network,
    Spring,
    ValveDashpot,
)
from shakerctl.model.polynomials import Polynomials

G_IN_S2 = 386.088  #: standard gravity, in/s^2 (converts added weight in lb to mass in lb-s^2/in)

MachineName = Literal["constant", "variable"]


def added_mass_lb_s2_in(added_weight_lb: float) -> float:
    """Mass of an attached weight: ``W / g`` in lb-s^2/in."""
    return added_weight_lb / G_IN_S2


def beam_damping_lb_s_in(damping_ratio: float, spring_lb_in: float, mass_lb_s2_in: float) -> float:
    """Viscous structural damping of the beam, ``c_b = 2 zeta sqrt(K m)``.

    ``m`` is the mass the beam spring carries when the boom is rigid (M1 + M2 for the constant
    machine, M1 + M2 + M3 for the variable one), so that ``zeta`` is the damping ratio of the
    beam mode of the rigid machine.
    """
    return 2.0 * damping_ratio * math.sqrt(spring_lb_in * mass_lb_s2_in)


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


@dataclass(frozen=True)
class ConstantMachine:
    """Constant-stroke (Wagco) machine, Kramer (1967) Fig. 11 and Eq. 1-9."""

    housing_mass_lb_s2_in: float  # M1
    boom_mass_lb_s2_in: float  # M2 with no added weight (boom + beam)
    crank_throw_in: float  # R
    beam_damping_ratio: float = 0.0
    name: MachineName = "constant"
    has_valve: ClassVar[bool] = False
    valve: ClassVar[ValveParams | None] = None

    def response(self, spring_lb_in: float, added_weight_lb: float = 0.0) -> Polynomials:
        """The beam's frequency response of a configuration (from its network)."""
        return self.plant(spring_lb_in, added_weight_lb).response()

    def plant(self, spring_lb_in: float, added_weight_lb: float = 0.0) -> Plant:
        m2 = self.boom_mass_lb_s2_in + added_mass_lb_s2_in(added_weight_lb)
        m1 = self.housing_mass_lb_s2_in
        cb = beam_damping_lb_s_in(self.beam_damping_ratio, spring_lb_in, m1 + m2)
        return Plant("constant", m1, m2, None, spring_lb_in, cb, self.crank_throw_in,
                     added_weight_lb, two_mass_network)


@dataclass(frozen=True)
class VariableMachine:
    """Variable-stroke machine, Kramer (1967) Fig. 14 and Eq. 12-15."""

    housing_mass_lb_s2_in: float  # M1
    slide_mass_lb_s2_in: float  # M2 (slide + cylinder barrel)
    rod_mass_lb_s2_in: float  # M3 with no added weight (piston rod + beam)
    crank_throw_in: float  # R
    beam_damping_ratio: float = 0.0
    valve: ValveParams = field(default_factory=ValveParams)
    name: MachineName = "variable"
    has_valve: ClassVar[bool] = True

    def response(self, spring_lb_in: float, added_weight_lb: float = 0.0) -> Polynomials:
        """The beam's frequency response of a configuration (from its network), a function
        of the valve's damping coefficient."""
        return self.plant(spring_lb_in, added_weight_lb).response()

    def plant(self, spring_lb_in: float, added_weight_lb: float = 0.0) -> Plant:
        m1 = self.housing_mass_lb_s2_in
        m2 = self.slide_mass_lb_s2_in
        m3 = self.rod_mass_lb_s2_in + added_mass_lb_s2_in(added_weight_lb)
        cb = beam_damping_lb_s_in(self.beam_damping_ratio, spring_lb_in, m1 + m2 + m3)
        return Plant("variable", m1, m2, m3, spring_lb_in, cb, self.crank_throw_in,
                     added_weight_lb, three_mass_network)


@dataclass(frozen=True)
class Plant:
    """One concrete configuration: masses, beam spring and damping, crank throw.

    ``m3`` is ``None`` for the constant machine (its beam is carried by M2).  ``layout``
    builds the configuration's network from these numbers (:func:`two_mass_network`,
    :func:`three_mass_network`): the one place of the machine's topology.
    """

    machine: MachineName
    m1: float
    m2: float
    m3: float | None
    k: float
    c_beam: float
    crank_throw_in: float
    added_weight_lb: float = 0.0
    layout: Callable[[Plant], Network] | None = field(default=None, compare=False, repr=False)

    def with_(self, **changes: float) -> Plant:
        return replace(self, **changes)  # type: ignore[arg-type]

    @property
    def network(self) -> Network:
        """The configuration as a lumped network (Kramer (1967) Fig. 11 and 14); the added
        weight is already in the beam body's mass."""
        if self.layout is None:
            raise ValueError("a plant needs its machine's layout (ConstantMachine.plant, "
                             "VariableMachine.plant)")
        return self.layout(self)

    def assembly(self) -> Assembly:
        """The configuration's equations (:func:`shakerctl.model.assembly.assemble`)."""
        return assemble(self.network, self.k)

    def response(self) -> Polynomials:
        """The beam's displacement per unit crank displacement: polynomials in ``s`` and the
        valve's coefficient (:func:`shakerctl.model.assembly.body_polynomials`)."""
        return body_polynomials(self.assembly(), self.network.beam)


def _beam_elements(plant: Plant, beam: str) -> tuple[Spring, Dashpot]:
    return (Spring("beam", beam, GROUND, plant.k),
            Dashpot("beam damping", beam, GROUND, plant.c_beam))


def two_mass_network(plant: Plant) -> Network:
    """Kramer (1967) Fig. 11: the housing M1, the crank to the boom + beam M2, the beam spring
    ``K`` with its structural damping ``c_b`` to ground."""
    return Network((Body("housing", plant.m1), Body("boom", plant.m2)),
                   (CrankLink("crank", "housing", "boom"), *_beam_elements(plant, "boom")),
                   "boom", plant.crank_throw_in)


def three_mass_network(plant: Plant) -> Network:
    """Kramer (1967) Fig. 14: the housing M1, the crank to the slide M2, the cylinder-valve
    dashpot from the slide to the piston rod + beam M3, the beam spring ``K`` with its
    structural damping ``c_b`` to ground."""
    if not plant.m3:
        raise ValueError("the three-mass network needs a positive rod mass M3")
    return Network((Body("housing", plant.m1), Body("slide", plant.m2), Body("rod", plant.m3)),
                   (CrankLink("crank", "housing", "slide"),
                    ValveDashpot("cylinder", "slide", "rod"), *_beam_elements(plant, "rod")),
                   "rod", plant.crank_throw_in)


Machine = ConstantMachine | VariableMachine
