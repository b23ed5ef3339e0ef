"""The shared shaker model: parameters, scenario, valve, linear state space and FRF.

The names below are imported from their modules on first use, so that reading and checking a
scenario (:mod:`shakerctl.model.scenario`) does not import python-control.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "accel_0p_in_s2": "linear", "beam_acceleration": "linear",
    "plant_frf": "linear", "statespace": "linear",
    "stroke_pp_in": "linear",
    "Configuration": "machine", "NetworkMachine": "machine", "Grid": "machine",
    "ValveParams": "params",
    "Body": "network", "CrankLink": "network", "Dashpot": "network", "Network": "network",
    "Spring": "network", "StructuralDamping": "network", "ValveDashpot": "network",
    "constant_stroke_machine": "kramer", "variable_stroke_machine": "kramer",
    "Scenario": "scenario", "load_scenario": "scenario",
    "damping_lb_s_in": "valve",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"shakerctl.model.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'shakerctl.model' has no attribute {name!r}")
