"""The shared shaker model: parameters, scenario, valve, linear state space and FRF."""

from shakerctl.model.linear import (
    accel_0p_in_s2,
    beam_acceleration,
    frf_constant,
    frf_variable,
    plant_frf,
    statespace,
    stroke_pp_in,
)
from shakerctl.model.params import ConstantMachine, Plant, ValveParams, VariableMachine
from shakerctl.model.scenario import Scenario, load_scenario
from shakerctl.model.valve import damping_lb_s_in

__all__ = [
    "ConstantMachine", "Plant", "Scenario", "ValveParams", "VariableMachine",
    "accel_0p_in_s2", "beam_acceleration", "damping_lb_s_in", "frf_constant", "frf_variable",
    "load_scenario", "plant_frf", "statespace", "stroke_pp_in",
]
