"""Figures of `shakerctl control`: the loop gains' Bode plot and the verification runs.

References
----------
python-control developers. python-control: frequency response of a transfer function.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from shakerctl.analyses.control import StrokeControl


def control_figure(res: StrokeControl) -> Any:
    """Loop gain ``L(jw)`` at every operating point (magnitude, phase) and the stroke and valve
    angle against time, open and closed loop, on each plant."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 7.5), layout="constrained")
    (ax_m, ax_s), (ax_p, ax_v) = fig.subplots(2, 2)
    f_hz = np.geomspace(0.01, 20.0, 1500)
    cmap = fig.colormaps["viridis"] if hasattr(fig, "colormaps") else None
    for i, p in enumerate(res.points):
        color = (cmap(i / max(len(res.points) - 1, 1)) if cmap is not None else None)
        resp = np.asarray(p.loop_gain(2j * np.pi * f_hz), dtype=complex)
        ax_m.semilogx(f_hz, 20 * np.log10(np.abs(resp)), color=color, lw=1.0,
                      label=f"{p.plant.stroke_pp_in:.2f} in ({p.plant.valve_deg:.1f} deg)")
        ax_p.semilogx(f_hz, np.degrees(np.unwrap(np.angle(resp))), color=color, lw=1.0)
    ax_m.axhline(0.0, color="k", lw=0.6)
    ax_m.axhline(-6.0, color="0.5", lw=0.6, ls="--")
    ax_m.set_ylabel("|L| (dB)")
    ax_m.set_title(f"Loop gain, {res.freq_cpm:g} cpm: GM >= {res.gain_margin_db:.1f} dB, "
                   f"PM >= {res.phase_margin_deg:.1f} deg")
    ax_m.legend(fontsize=7, title="operating stroke", title_fontsize=7)
    ax_m.grid(True, alpha=0.3)
    ax_p.axhline(-180.0, color="k", lw=0.6)
    ax_p.axhline(-135.0, color="0.5", lw=0.6, ls="--")
    ax_p.set_xlabel("frequency (Hz)")
    ax_p.set_ylabel("phase of L (deg)")
    ax_p.grid(True, alpha=0.3)
    ax_s.plot(res.target_t_s, res.target_pp_in, "k--", lw=1.2, label="target")
    for j, c in enumerate(res.cases):
        ax_s.plot(c.open_loop.cycle_t_s, c.open_loop.cycle_pp_in, color=f"C{j}", ls=":",
                  lw=1.0, label=f"{c.name}, open ({100 * c.rms_error_rel_open:.1f} %)")
        ax_s.plot(c.closed_loop.cycle_t_s, c.closed_loop.cycle_pp_in, color=f"C{j}", lw=1.2,
                  label=f"{c.name}, closed ({100 * c.rms_error_rel_closed:.1f} %)")
        ax_v.plot(c.closed_loop.t_s, c.closed_loop.valve_deg, color=f"C{j}", lw=1.0,
                  label=f"{c.name}, closed")
    ax_v.plot(res.schedule_t_s, res.schedule_valve_deg, "k:", lw=1.0,
              label="schedule (feedforward)")
    ax_s.set_ylabel("stroke, peak-to-peak (in)")
    ax_s.set_title(f"Verification ({res.model} model): rms error / end stroke")
    ax_s.legend(fontsize=7)
    ax_s.grid(True, alpha=0.3)
    ax_v.set_xlabel("time (s)")
    ax_v.set_ylabel("valve angle (deg)")
    ax_v.set_title(f"valve (rate limit {res.rate_limit_deg_s:g} deg/s, max "
                   f"{res.max_rate_deg_s:.1f} deg/s)")
    ax_v.legend(fontsize=7)
    ax_v.grid(True, alpha=0.3)
    return fig
