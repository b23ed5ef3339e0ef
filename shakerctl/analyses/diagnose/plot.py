"""The diagnosis's figure: residuals of the baseline and the chosen model, per machine."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def residuals_plot(diag: Any) -> Figure:
    """Stroke residuals (in units of the gauge's 1/32 in) and acceleration log-ratios of the
    baseline and the chosen model against crank speed, one row per machine.

    Parameters
    ----------
    diag
        the :class:`~shakerctl.analyses.diagnose.result.Diagnosis` (not imported here: its
        :meth:`plot` calls this).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    rows = list(diag.machines.values())
    fig = Figure(figsize=(10, 3.6 * len(rows)), layout="constrained")
    axs = fig.subplots(len(rows), 2, squeeze=False)
    for r, md in enumerate(rows):
        p = md.problem
        for c, (qty, has) in enumerate((("stroke", p.has_s), ("accel", p.has_a))):
            ax = axs[r][c]
            for res, style, lab in ((md.baseline, "o", "baseline"),
                                    (md.chosen, "s", f"chosen: {md.best_effect}")):
                if qty == "stroke":
                    y = (p.stroke - res.stroke_model) / p.stroke_res
                else:
                    y = np.log(p.accel / np.maximum(res.accel_model, 1e-9))
                jitter = (0.0 if res is md.baseline else 4.0)
                ax.plot(p.freq[has] + jitter, y[has], style, mfc="none" if
                        res is md.baseline else None, ms=5, label=lab)
                if md.best_effect == "none":
                    break
            ax.axhline(0.0, color="k", lw=0.6)
            if qty == "stroke":
                ax.axhspan(-1, 1, color="0.9", zorder=0)
                ax.set_ylabel("stroke residual / (1/32 in)")
            else:
                ax.set_ylabel("ln(measured / model) acceleration")
            ax.set_xlabel("crank speed, cpm")
            ax.set_title(f"{md.machine} machine: {qty}")
            ax.legend(fontsize=8)
    return fig
