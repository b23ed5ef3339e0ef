"""What every evaluation of a candidate model needs besides its parameters."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.model.params import ConstantMachine, VariableMachine
from shakerctl.model.scenario import MeasurementModel

Arr = NDArray[np.float64]


@dataclass(frozen=True)
class Context:
    """The machine, its structural beam damping and the measurement model."""

    machine: ConstantMachine | VariableMachine
    beam_damping_ratio: float
    measurement: MeasurementModel


# evaluate(ctx, freq_cpm, spring_lb_in, added_weight_lb, local (n,) or None, theta (n, d))
Evaluator = Callable[[Context, Arr, Arr, Arr, Arr | None, Arr], tuple[Arr, Arr]]
