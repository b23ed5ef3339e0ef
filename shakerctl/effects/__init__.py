"""Physical effects that extend the baseline model (see :mod:`shakerctl.effects.base`)."""

from shakerctl.effects import (  # noqa: F401  (importing registers them)
    block_mass,
    bracket,
    clearance,
    coulomb_friction,
    crank_throw,
    fluid_compliance,
    hitch,
    orifice_quadratic,
    rod_kinematics,
    support_stiffness,
)
from shakerctl.effects.base import EFFECTS, Effect, effects_for, not_applicable
from shakerctl.effects.block_mass import BlockMass
from shakerctl.effects.bracket import Bracket
from shakerctl.effects.clearance import Clearance
from shakerctl.effects.coulomb_friction import CoulombFriction
from shakerctl.effects.crank_throw import CrankThrow
from shakerctl.effects.fluid_compliance import FluidCompliance
from shakerctl.effects.hitch import Hitch
from shakerctl.effects.orifice_quadratic import OrificeQuadratic
from shakerctl.effects.rod_kinematics import RodKinematics
from shakerctl.effects.support_stiffness import SupportStiffness

__all__ = ["EFFECTS", "BlockMass", "Bracket", "Clearance", "CoulombFriction", "CrankThrow",
           "Effect", "FluidCompliance", "Hitch", "OrificeQuadratic", "RodKinematics",
           "SupportStiffness", "effects_for", "not_applicable"]
