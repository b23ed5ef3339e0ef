"""Bode families of an extended sweep (:mod:`.extended_sweep`): the linear and the extended
model's strokes overlaid, the points with no period-1 steady state marked."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from shakerctl.analyses.extended_sweep import ExtendedSweepResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def plot_bode(res: ExtendedSweepResult, spring_index: int = 0, weight_index: int = 0,
              title: str | None = None) -> Figure:
    """Stroke (log scale) against frequency: linear (solid) and extended (dashed) per curve,
    non-periodic extended points (medians over cycles) as crosses, jumps as open circles; the
    linear phase below.

    Machine with a valve: one curve pair per damping value or valve angle at one spring /
    added weight.  Without: one pair per spring x added weight configuration.
    """
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    lin = res.linear
    fig = Figure(figsize=(9.5, 6.0), layout="constrained")
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    curves: list[tuple[str, tuple[int, int, int]]] = []
    if lin.damping_lb_s_in is None:
        for i, k in enumerate(lin.spring_lb_in):
            for j, w in enumerate(lin.added_weight_lb):
                curves.append((f"K = {k:g} lb/in, W = {w:g} lb", (i, j, 0)))
        where = "constant-stroke machine"
    else:
        for m, c in enumerate(lin.damping_lb_s_in):
            label = (f"valve {lin.valve_deg[m]:g} deg (C = {c:.3g} lb-s/in)"
                     if lin.valve_deg is not None else f"C = {c:g} lb-s/in")
            curves.append((label, (spring_index, weight_index, m)))
        where = (f"variable-stroke machine, K = {lin.spring_lb_in[spring_index]:g} lb/in, "
                 f"W = {lin.added_weight_lb[weight_index]:g} lb")
    cmap = colormaps["viridis"]
    colors: list[Any] = [cmap(x) for x in np.linspace(0.0, 0.9, max(len(curves), 1))]
    f = lin.freq_cpm
    marked = False
    for n, (label, ix) in enumerate(curves):
        ax_m.plot(f, lin.stroke_pp_in[ix], color=colors[n], lw=1.2, label=label)
        ext: NDArray[np.float64] = res.stroke_pp_in[ix]
        ax_m.plot(f, ext, color=colors[n], lw=1.4, ls="--")
        bad = ~res.periodic[ix]
        if bad.any():
            ax_m.plot(f[bad], ext[bad], "x", color=colors[n], ms=4)
            marked = True
        jp = res.jump[ix]
        if jp.any():
            ax_m.plot(f[jp], ext[jp], "o", mfc="none", color=colors[n], ms=6)
        ax_p.plot(f, lin.phase_deg[ix], color=colors[n], lw=1.2)
    ax_m.plot([], [], color="0.3", lw=1.2, label="linear")
    ax_m.plot([], [], color="0.3", lw=1.4, ls="--", label=f"extended ({res.fitted.model})")
    if marked:
        ax_m.plot([], [], "x", color="0.3", ms=4, label="extended: no period-1 steady state")
    ax_m.set_yscale("log")
    ax_m.set_ylabel("stroke, peak-to-peak (in)")
    ax_p.set_ylabel("phase of beam vs crank (deg), linear")
    ax_p.set_xlabel("crank speed (cpm)")
    ax_p.set_yticks([-180, -90, 0, 90, 180])
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    ax_m.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(title or f"Bode family, linear and extended model, {where}", fontsize=10)
    return fig
