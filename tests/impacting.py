"""A batch of impacting clearance points: the compiled kernel's test and benchmark share it."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from shakerctl.effects import Clearance
from shakerctl.model.machine import NetworkMachine
from shakerctl.model.scenario import MeasurementModel
from shakerctl.model.units import cpm_to_rad_s
from shakerctl.solvers.build import build_model
from shakerctl.solvers.dynamics import FArray, Model
from shakerctl.solvers.steady import linear_guess

FREQ_CPM = (325.0, 408.0, 457.0, 535.0, 600.0, 700.0)


class Batch(NamedTuple):
    plants: list[object]
    damping: FArray | None
    model: Model
    omega: FArray
    x0: FArray


def impacting_batch(machine: NetworkMachine, meas: MeasurementModel,
                    repeats: int) -> Batch:
    """``FREQ_CPM`` repeated ``repeats`` times, gap 0.08 in, contact 5e4 lb/in, from the
    linear guess (K = 38 lb/in on the constant machine, 68 lb/in and C = 2 lb-s/in on the
    variable one; no added weight)."""
    constant = not machine.has_valve
    freq = np.tile(FREQ_CPM, repeats)
    plants = [machine.plant(38.0 if constant else 68.0, 0.0) for _ in freq]
    damp = None if constant else np.full(freq.size, 2.0)
    model = build_model(plants, damp, Clearance(gap_in=0.08, contact_stiffness_lb_in=5e4))
    omega = np.asarray(cpm_to_rad_s(freq), float)
    return Batch(plants, damp, model, omega, linear_guess(model, omega, meas)["state0"])
