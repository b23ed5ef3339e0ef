"""The thesis's two machines as networks (the ``[constant]`` and ``[variable]`` tables).

Kramer (1967), "Theoretical Analysis": the constant-stroke (Wagco) machine is two masses and
the beam spring (Fig. 11); the variable-stroke machine is three masses with the cylinder-valve
dashpot between the slide and the piston rod (Fig. 14).  Both are networks like any other
machine's (:class:`~shakerctl.model.machine.NetworkMachine`): the beam spring ``K`` is the test
configuration's, the added weight is clamped to the beam's body, and the beam's structural
damping is a ratio of critical of the rigid machine's beam mode
(:class:`~shakerctl.model.network.StructuralDamping`).  Masses are in lb-s^2/in, the crank
throw in in.

References
----------
Kramer, J. R. (1967). A hydraulic damping approach to variable stroke tree shaker design.
Theoretical Analysis, Fig. 11 and 14, Eq. 1-15.
"""

from __future__ import annotations

from shakerctl.model.machine import NetworkMachine
from shakerctl.model.network import (
    GROUND,
    Body,
    CrankLink,
    Network,
    Spring,
    StructuralDamping,
    ValveDashpot,
)
from shakerctl.model.params import ValveParams


def constant_stroke_machine(housing_mass_lb_s2_in: float, boom_mass_lb_s2_in: float,
                            crank_throw_in: float, beam_damping_ratio: float = 0.0,
                            name: str = "constant") -> NetworkMachine:
    """Kramer (1967) Fig. 11: the housing M1, the crank to the boom + beam M2 (which carries
    the added weight), the beam spring ``K`` with its structural damping to ground.

    Parameters
    ----------
    housing_mass_lb_s2_in
        M1, the crankshaft housing.
    boom_mass_lb_s2_in
        M2 with no added weight (the boom and the beam).
    crank_throw_in
        the crank throw ``R``.
    beam_damping_ratio
        the beam's structural damping, a ratio of critical.
    name
        the machine's name in its scenario.
    """
    net = Network((Body("housing", housing_mass_lb_s2_in, label="M1, housing mass"),
                   Body("boom", boom_mass_lb_s2_in, carries_added_weight=True,
                        label="M2, boom + beam mass (no added weight)")),
                  (CrankLink("crank", "housing", "boom"),
                   *_beam("boom", beam_damping_ratio)), "boom", crank_throw_in)
    return NetworkMachine(name, net, None, "constant-stroke machine (Kramer (1967), Fig. 11)")


def variable_stroke_machine(housing_mass_lb_s2_in: float, slide_mass_lb_s2_in: float,
                            rod_mass_lb_s2_in: float, crank_throw_in: float,
                            beam_damping_ratio: float = 0.0,
                            valve: ValveParams | None = None,
                            name: str = "variable") -> NetworkMachine:
    """Kramer (1967) Fig. 14: the housing M1, the crank to the slide M2, the cylinder-valve
    dashpot from the slide to the piston rod + beam M3 (which carries the added weight), the
    beam spring ``K`` with its structural damping to ground.

    Parameters
    ----------
    housing_mass_lb_s2_in
        M1, the crankshaft housing.
    slide_mass_lb_s2_in
        M2, the slide and the cylinder barrel.
    rod_mass_lb_s2_in
        M3 with no added weight (the piston rod and the beam).
    crank_throw_in
        the crank throw ``R``.
    beam_damping_ratio
        the beam's structural damping, a ratio of critical.
    valve
        the metering valve's law (default :class:`~shakerctl.model.params.ValveParams`).
    name
        the machine's name in its scenario.
    """
    net = Network((Body("housing", housing_mass_lb_s2_in, label="M1, housing mass"),
                   Body("slide", slide_mass_lb_s2_in, label="M2, slide + cylinder barrel mass"),
                   Body("rod", rod_mass_lb_s2_in, carries_added_weight=True,
                        label="M3, piston rod + beam mass (no added weight)")),
                  (CrankLink("crank", "housing", "slide"), ValveDashpot("cylinder", "slide", "rod"),
                   *_beam("rod", beam_damping_ratio)), "rod", crank_throw_in)
    return NetworkMachine(name, net, valve if valve is not None else ValveParams(),
                          "variable-stroke machine (Kramer (1967), Fig. 14)")


def _beam(body: str, ratio: float) -> tuple[Spring, StructuralDamping]:
    return (Spring("beam", body, GROUND, None),
            StructuralDamping("beam damping", body, GROUND, float(ratio)))
