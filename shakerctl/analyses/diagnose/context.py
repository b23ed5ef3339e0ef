"""What every evaluation of a candidate model needs besides its parameters."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from shakerctl.model.machine import Configuration, NetworkMachine
from shakerctl.model.scenario import MeasurementModel

Arr = NDArray[np.float64]


@dataclass(frozen=True)
class Context:
    """The machine, its structural beam damping and the measurement model."""

    machine: NetworkMachine
    beam_damping_ratio: float
    measurement: MeasurementModel

    def plants(self, spring_lb_in: Arr, added_weight_lb: Arr) -> list[Configuration]:
        """The plant of every point (one object per distinct configuration), with the
        context's beam damping."""
        machine = self.machine.with_beam_damping_ratio(self.beam_damping_ratio)
        made: dict[tuple[float, float], Configuration] = {}
        out = []
        for ki, wi in zip(spring_lb_in, added_weight_lb, strict=True):
            key = (float(ki), float(wi))
            if key not in made:
                made[key] = machine.plant(*key)
            out.append(made[key])
        return out


# evaluate(ctx, freq_cpm, spring_lb_in, added_weight_lb, local (n,) or None, theta (n, d))
Evaluator = Callable[[Context, Arr, Arr, Arr, Arr | None, Arr], tuple[Arr, Arr]]
