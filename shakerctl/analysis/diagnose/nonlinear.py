"""Nonlinear candidates through the fast periodic steady state of :mod:`shakerctl.analysis.steady`.

A batch of points (one table of the fit) holds several global-parameter sets; the points are
grouped by parameter set and each group is one :func:`~shakerctl.analysis.steady.steady_states`
call with one effect instance (that function takes one effect for all its points).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from shakerctl.analysis.diagnose.candidates import Context
from shakerctl.effects import EFFECTS

Arr = NDArray[np.float64]


def evaluate(effect: str, ctx: Context, f: Arr, k: Arr, w: Arr, local: Arr | None,
             theta: Arr) -> tuple[Arr, Arr]:
    """Stroke p-p and filtered acceleration 0-p of ``effect`` at a batch of points."""
    from shakerctl.analysis.steady import steady_states

    cls = EFFECTS[effect]
    names = list(cls.param_ranges)
    machine = dataclasses.replace(ctx.machine, beam_damping_ratio=ctx.beam_damping_ratio)
    n = len(f)
    stroke = np.full(n, np.nan)
    accel = np.full(n, np.nan)
    th = np.asarray(theta, dtype=float).reshape(n, len(names))
    if len(names):
        uniq, inv = np.unique(th, axis=0, return_inverse=True)
        inv = inv.ravel()
    else:
        uniq, inv = np.zeros((1, 0)), np.zeros(n, dtype=np.int64)
    for u in range(len(uniq)):
        sel = np.flatnonzero(inv == u)
        eff = cls(**{nm: float(v) for nm, v in zip(names, uniq[u], strict=True)})
        plants = [machine.plant(float(k[i]), float(w[i])) for i in sel]
        damping = None if local is None else np.asarray(local, dtype=float)[sel]
        r = steady_states(plants, f[sel], damping, eff, ctx.measurement)
        stroke[sel] = r.stroke_pp_in
        accel[sel] = r.accel_0p_in_s2
    return stroke, accel
