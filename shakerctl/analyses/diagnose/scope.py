"""Which candidates a machine's diagnosis tries: the effects whose element the machine has,
those its readings can show."""

from __future__ import annotations

import numpy as np

from shakerctl.analyses.diagnose.candidates import SENSOR
from shakerctl.analyses.diagnose.fit import Problem
from shakerctl.effects import not_applicable
from shakerctl.model.network import Network


def skipped(network: Network, prob: Problem, gain_bound: float | None) -> dict[str, str]:
    """The candidates a machine's diagnosis leaves out, with the reason: the effects whose
    element the machine lacks (:meth:`shakerctl.effects.base.Effect.missing`), the blocks'
    mass without a reading at an added weight, and the gain where the readings bound it below
    its range (:func:`.checks.gain_bounds`).

    Parameters
    ----------
    network
        the machine's network.
    prob
        its readings.
    gain_bound
        the readings' model-free bound of an acceleration gain (``gain_upper_bound`` of
        :func:`.checks.accel_ratio`; None where no point has both readings).

    Returns
    -------
    dict
        candidate name -> why it is left out.
    """
    out = not_applicable(network)
    if not np.any(prob.weight > 0):
        out.setdefault("block_mass", "no reading at an added weight: the blocks cannot show")
    if gain_bound is not None and gain_bound <= SENSOR.min:
        out["sensor_gain"] = (f"the readings bound an acceleration gain at {gain_bound:.3g}, below "
                              f"the gain's range ({SENSOR.min:g}-{SENSOR.max:g})")
    return out
