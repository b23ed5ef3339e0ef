"""Which candidates a machine's diagnosis tries: the effects whose element the machine has,
those its readings can show."""

from __future__ import annotations

import numpy as np

from shakerctl.analyses.diagnose import checks
from shakerctl.analyses.diagnose.candidates import SENSOR
from shakerctl.analyses.diagnose.fit import Problem
from shakerctl.effects import not_applicable
from shakerctl.model.network import Network


def skipped(network: Network, prob: Problem) -> dict[str, str]:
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

    Returns
    -------
    dict
        candidate name -> why it is left out.
    """
    out = not_applicable(network)
    if not np.any(prob.weight > 0):
        out.setdefault("block_mass", "no reading at an added weight: the blocks cannot show")
    bound = checks.accel_ratio(prob)["gain_upper_bound"]
    if bound is not None and bound <= SENSOR.min:
        out["sensor_gain"] = (f"the readings bound an acceleration gain at {bound:.3g}, below "
                              f"the gain's range ({SENSOR.min:g}-{SENSOR.max:g})")
    return out
